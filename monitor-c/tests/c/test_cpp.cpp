// The C++17 wrapper (tp2p_monitor.hpp) on the paper's Example 2: p = 1.25, c = 0.75,
// sigma_max = (pickup_box, open_door). Built with -std=c++17 -fno-exceptions -fno-rtti under
// AddressSanitizer and UndefinedBehaviorSanitizer by tests/tests/c_api.rs.
//
// Usage: test_cpp EXAMPLE2.wfa
#include <cmath>
#include <cstdio>
#include <cstring>

#include "tp2p_monitor.hpp"

namespace {

int passed = 0;
int failed = 0;

void check(bool ok, const char *what) {
    std::printf("test %s ... %s\n", what, ok ? "ok" : "FAILED");
    (ok ? passed : failed)++;
}

// Storage the task borrows: static, so it outlives every object below.
std::uint8_t file[256];

}  // namespace

int main(int argc, char **argv) {
    if (argc != 2) return 2;
    std::FILE *f = std::fopen(argv[1], "rb");
    if (!f) return 2;
    std::size_t len = std::fread(file, 1, sizeof file, f);
    std::fclose(f);

    const tp2p::Task task(file, len);
    check(task.ok() && task.len() == 2 && task.n_events() == 2, "task_loads");
    const auto pickup_box = task.event("pickup_box");
    const auto open_door = task.event("open_door");
    check(pickup_box == 0 && open_door == 1 && !task.event("close_door"), "event_ids");
    check(task.name(1) == "open_door" && task.name(TP2P_EPSILON).empty(), "event_names");

    tp2p::Monitor monitor(task);
    check(monitor.ok() && monitor.expected() == *pickup_box, "monitor_init");
    monitor.step(*pickup_box);
    monitor.step(*open_door);
    check(monitor.done() && monitor.score() == 1.5625, "f_sigma_max_is_1_5625");
    monitor.reset();
    const tp2p::Shaper shaper = tp2p::Shaper::paper(1.0, 0.1);
    double total = 0.0;
    const std::uint16_t word[] = {*pickup_box, *pickup_box, TP2P_EPSILON, *open_door};
    for (std::uint16_t e : word) {
        const std::optional<tp2p_step> step = monitor.step(e);
        if (step) total += tp2p::total(shaper.reward(0.0, *step, monitor.len(), TP2P_EPISODE_RUNNING));
    }
    check(monitor.score() == 1.171875, "f_pickup_box_pickup_box_open_door_is_1_171875");
    check(std::fabs(total - 1.9) < 1e-12, "paper_shaping_sums_to_1_9");
    check(!monitor.step(7) && monitor.progress() == 2, "unknown_id_changes_nothing");
    const auto waved = task.resolve("wave", TP2P_UNKNOWN_OFF_TASK);
    check(waved == TP2P_OTHER && monitor.step(*waved)->kind == TP2P_STEP_DEVIATED, "unknown_name_off_task");
    check(!task.resolve("wave", TP2P_UNKNOWN_ERROR), "unknown_name_refused");

    // Failures are values, not exceptions: a bad file, a monitor of it, a bad shaper.
    const tp2p::Task bad(file, 3);
    check(!bad && bad.status() == TP2P_ERR_TRUNCATED, "truncated_file_is_an_error");
    tp2p::Monitor orphan(bad);
    check(!orphan && orphan.status() == TP2P_ERR_NOT_LOADED && !orphan.step(0), "monitor_of_bad_task");
    check(std::isnan(orphan.score()) && orphan.expected() == TP2P_EPSILON, "neutral_values");
    const tp2p::Shaper wrong = tp2p::Shaper::potential(1.5, 1.0);
    tp2p_step any{};
    check(!wrong && wrong.status() == TP2P_ERR_BAD_GAMMA &&
              std::isnan(wrong.reward(0.0, any, 2, TP2P_EPISODE_RUNNING).shaping),
          "bad_shaper_is_an_error");
    check(std::strcmp(tp2p::to_string(TP2P_ERR_TRUNCATED), "task file is truncated") == 0, "status_text");

    // Objects are values: copies are independent.
    tp2p::Monitor copy = monitor;
    copy.reset();
    check(copy.progress() == 0 && monitor.progress() == 2, "copies_are_independent");

    std::printf("c++: %d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
