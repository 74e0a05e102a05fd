/*
 * tp2p_monitor.hpp: a small C++17 wrapper over tp2p_monitor.h. No exceptions, no allocation,
 * no virtual calls: each class holds its C object by value and sets it up in its constructor,
 * so a Task, Monitor or Shaper is never used before it is initialised. Whether that worked is
 * ok() / status(); every call on one that did not work returns its error (or a neutral value,
 * as the C function does for NULL).
 *
 *   static const uint8_t file[] = { ... };  // from `tp2p compile`, e.g. via xxd -i
 *   tp2p::Task task(file, sizeof file);     // borrows `file`: keep it alive
 *   tp2p::Monitor monitor(task);            // copies what it needs from the task
 *   tp2p::Shaper shaper = tp2p::Shaper::paper(1.0, 0.1);
 *   if (!task || !monitor || !shaper) return tp2p_status_str(task.status());
 *   if (auto step = monitor.step(task.resolve("pickup_box").value_or(TP2P_EPSILON))) {
 *       double r = tp2p::total(shaper.reward(0.0, *step, monitor.len(), TP2P_EPISODE_RUNNING));
 *   }
 *
 * License: MIT OR Apache-2.0. Reference: docs/c.md.
 */
#ifndef TP2P_MONITOR_HPP
#define TP2P_MONITOR_HPP

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "tp2p_monitor.h"

namespace tp2p {

/* A description of `status` (static, never NULL). */
inline const char *to_string(tp2p_status status) noexcept { return tp2p_status_str(status); }

/* env + shaping. */
inline double total(const tp2p_reward &r) noexcept { return r.env + r.shaping; }

/* A task file, loaded and checked on construction. It borrows the bytes: they must outlive it. */
class Task {
  public:
    Task(const std::uint8_t *bytes, std::size_t len) noexcept
        : status_(tp2p_task_load(&task_, bytes, len)) {}
    template <std::size_t N>
    explicit Task(const std::uint8_t (&bytes)[N]) noexcept : Task(bytes, N) {}

    bool ok() const noexcept { return status_ == TP2P_OK; }
    explicit operator bool() const noexcept { return ok(); }
    /* TP2P_OK, or why the file did not load. */
    tp2p_status status() const noexcept { return status_; }

    /* The id of the event called `name`, or nothing. */
    std::optional<std::uint16_t> event(std::string_view name) const noexcept {
        std::uint16_t id = TP2P_EPSILON;
        if (tp2p_task_event(&task_, name.data(), name.size(), &id) != TP2P_OK) return std::nullopt;
        return id;
    }
    /* The event `name` stands for under `rule` (tp2p_task_resolve): its id, TP2P_OTHER or
     * TP2P_EPSILON; nothing when refused. */
    std::optional<std::uint16_t> resolve(std::string_view name,
                                         tp2p_unknown_event rule = TP2P_UNKNOWN_OFF_TASK) const noexcept {
        std::uint16_t id = TP2P_EPSILON;
        if (tp2p_task_resolve(&task_, name.data(), name.size(), rule, &id) != TP2P_OK) return std::nullopt;
        return id;
    }
    /* The name of `event` (a view into the file's bytes), or empty for eps and unknown ids. */
    std::string_view name(std::uint16_t event) const noexcept {
        const char *name = nullptr;
        std::size_t len = 0;
        if (tp2p_task_name(&task_, event, &name, &len) != TP2P_OK) return {};
        return std::string_view(name, len);
    }
    /* n = |sigma_max| (0 unless ok()). */
    std::uint16_t len() const noexcept { return tp2p_task_len(&task_); }
    /* The vocabulary size (0 unless ok()). */
    std::uint16_t n_events() const noexcept { return tp2p_task_n_events(&task_); }
    const tp2p_task *get() const noexcept { return &task_; }

  private:
    tp2p_task task_{};
    tp2p_status status_;
};

/* The compiled accepting monitor of a task, at progress 0 after construction. */
class Monitor {
  public:
    explicit Monitor(const Task &task) noexcept : status_(tp2p_monitor_init(&monitor_, task.get())) {}

    bool ok() const noexcept { return status_ == TP2P_OK; }
    explicit operator bool() const noexcept { return ok(); }
    /* TP2P_OK, or why it could not be set up (the task did not load). */
    tp2p_status status() const noexcept { return status_; }

    /* Reads one event (an id of the task, or TP2P_EPSILON); writes what it did to `out`. */
    tp2p_status step(std::uint16_t event, tp2p_step &out) noexcept {
        return ok() ? tp2p_monitor_step(&monitor_, event, &out) : status_;
    }
    /* Reads one event; nothing for an unknown id (then nothing changes). */
    std::optional<tp2p_step> step(std::uint16_t event) noexcept {
        tp2p_step out{};
        if (step(event, out) != TP2P_OK) return std::nullopt;
        return out;
    }
    void reset() noexcept {
        if (ok()) tp2p_monitor_reset(&monitor_);
    }
    std::uint16_t progress() const noexcept { return ok() ? tp2p_monitor_progress(&monitor_) : 0; }
    std::uint16_t len() const noexcept { return ok() ? tp2p_monitor_len(&monitor_) : 0; }
    bool done() const noexcept { return ok() && tp2p_monitor_done(&monitor_); }
    std::uint64_t deviations() const noexcept { return ok() ? tp2p_monitor_deviations(&monitor_) : 0; }
    std::uint16_t expected() const noexcept {
        return ok() ? tp2p_monitor_expected(&monitor_) : TP2P_EPSILON;
    }
    double score() const noexcept { return tp2p_monitor_score(ok() ? &monitor_ : nullptr); }
    double log_score() const noexcept { return tp2p_monitor_log_score(ok() ? &monitor_ : nullptr); }
    const tp2p_monitor *get() const noexcept { return ok() ? &monitor_ : nullptr; }

  private:
    tp2p_monitor monitor_{};
    tp2p_status status_;
};

/* A reward shaper: Shaper::paper (Def. 4.7) or Shaper::potential. */
class Shaper {
  public:
    static Shaper paper(double r_p, double r_c) noexcept {
        Shaper s;
        s.status_ = tp2p_shaper_paper(&s.shaper_, r_p, r_c);
        return s;
    }
    static Shaper potential(double gamma, double scale) noexcept {
        Shaper s;
        s.status_ = tp2p_shaper_potential(&s.shaper_, gamma, scale);
        return s;
    }

    bool ok() const noexcept { return status_ == TP2P_OK; }
    explicit operator bool() const noexcept { return ok(); }
    tp2p_status status() const noexcept { return status_; }

    /* The shaped reward of one step of a task of `n` events (shaping NaN unless ok()). */
    tp2p_reward reward(double env, const tp2p_step &step, std::uint16_t n,
                       tp2p_episode_end end) const noexcept {
        return tp2p_shaper_reward(&shaper_, env, &step, n, end);
    }

  private:
    Shaper() noexcept = default;
    tp2p_shaper shaper_{};
    tp2p_status status_ = TP2P_ERR_NOT_LOADED;
};

}  // namespace tp2p

#endif /* TP2P_MONITOR_HPP */
