/*
 * Footprint of the monitor from C (as tests/embedded/src/bin/fp_monitor.rs is the Rust one's):
 * load the host's task file from flash, step events through tp2p_monitor_step, shape rewards,
 * score. Prints FOOTPRINT lines for scripts/embedded-check: instructions per event for the same
 * event streams as the Rust program (a robot-like mix, eps only, off-task only, advances) and
 * the peak stack of a boot-and-run workload.
 */
#include <string.h>

#include "blobs.h"
#include "harness.h"
#include "tp2p_monitor.h"

static uint16_t events[EVENTS];

/* tests/embedded/src/lib.rs's event_mix: per step 45% eps, 5% the next event of sigma_max
 * (while there is one), else an off-task event; the same LCG, so the same stream. */
static void event_mix(const uint16_t *sigma, uint16_t n, uint16_t n_events) {
    uint32_t x = 0x12345678u, k = 0;
    int i;
    for (i = 0; i < EVENTS; i++) {
        uint32_t r;
        x = x * 1664525u + 1013904223u;
        r = (x >> 16) % 100;
        if (r < 45) {
            events[i] = TP2P_EPSILON;
        } else if (r < 50 && k < n) {
            events[i] = sigma[k++];
        } else {
            uint16_t skip = k < n ? sigma[k] : 0xFFFFu;
            uint16_t id = (uint16_t)((x >> 8) % n_events);
            if (id == skip) id = (uint16_t)((id + 1) % n_events);
            events[i] = id;
        }
    }
}

/* The timed loops walk a pointer, as the Rust program's slice loops do (an index loop makes GCC
 * reload the array's address after each call on the M0: one instruction the Rust loop lacks). */
__attribute__((noinline, noclone)) static uint32_t base_loop(const counter *c, const uint16_t *ev, int n) {
    const uint16_t *p, *end = ev + n;
    uint32_t t0 = counter_now(), t1;
    for (p = ev; p != end; p++) {
        uint16_t e = *p;
        /* As tests/embedded's base_loop, whose black_box(e) keeps each event in memory. */
        __asm__ volatile("" : : "r"(&e) : "memory");
    }
    t1 = counter_now();
    return counter_insns(c, t0, t1);
}

/* Instructions for stepping a copy of `m` through `n` events (the call included). */
__attribute__((noinline, noclone)) static uint32_t time_steps(const counter *c, const tp2p_monitor *m,
                                                     const uint16_t *ev, int n) {
    tp2p_monitor copy = *m;
    tp2p_step step;
    const uint16_t *p, *end = ev + n;
    uint32_t t0 = counter_now(), t1;
    for (p = ev; p != end; p++) {
        tp2p_status st = tp2p_monitor_step(&copy, *p, &step);
        __asm__ volatile("" : : "r"(st) : "memory");
    }
    t1 = counter_now();
    return counter_insns(c, t0, t1);
}

/* What a firmware does per boot and per event: load, step, reward, score. */
__attribute__((noinline)) static uint32_t workload(void) {
    tp2p_task task;
    tp2p_monitor m;
    tp2p_shaper shaper;
    tp2p_step s;
    double acc = 0.0;
    if (tp2p_task_load(&task, host_wfa, BLOB_LEN(host_wfa)) != TP2P_OK ||
        tp2p_shaper_paper(&shaper, 1.0, 0.1) != TP2P_OK || tp2p_monitor_init(&m, &task) != TP2P_OK)
        return 0;
    while (!tp2p_monitor_done(&m)) {
        if (tp2p_monitor_step(&m, tp2p_monitor_expected(&m), &s) != TP2P_OK) return 0;
        acc += tp2p_shaper_reward(&shaper, 0.0, &s, tp2p_monitor_len(&m), TP2P_EPISODE_RUNNING).shaping;
    }
    return (uint32_t)(acc + tp2p_monitor_score(&m) + tp2p_monitor_log_score(&m));
}

/* sigma_max, read off a scratch monitor (the API has no other view of it). */
static uint16_t sigma_of(const tp2p_monitor *m, uint16_t *sigma) {
    tp2p_monitor scratch = *m;
    tp2p_step s;
    uint16_t n = 0;
    while (!tp2p_monitor_done(&scratch) && n < TP2P_MAX_SEQUENCE) {
        sigma[n] = tp2p_monitor_expected(&scratch);
        if (tp2p_monitor_step(&scratch, sigma[n++], &s) != TP2P_OK) break;
    }
    return n;
}

/* Advances: 16 runs through a 64-event sigma_max, with a reset before each (timed alike in the
 * base loop, so only the steps remain). */
static void report_advances(const counter *c) {
    tp2p_task task;
    tp2p_monitor m;
    tp2p_step step;
    uint16_t sigma[TP2P_MAX_SEQUENCE], n;
    uint32_t t0, t1, total, base;
    int r, i;
    if (tp2p_task_load(&task, long_wfa, BLOB_LEN(long_wfa)) != TP2P_OK ||
        tp2p_monitor_init(&m, &task) != TP2P_OK)
        exit_qemu(0);
    n = sigma_of(&m, sigma);
    t0 = counter_now();
    for (r = 0; r < EVENTS / n; r++) {
        tp2p_monitor_reset(&m);
        for (i = 0; i < n; i++) {
            tp2p_status st = tp2p_monitor_step(&m, sigma[i], &step);
            __asm__ volatile("" : : "r"(st) : "memory");
        }
    }
    t1 = counter_now();
    total = counter_insns(c, t0, t1);
    if (!tp2p_monitor_done(&m)) exit_qemu(0);
    t0 = counter_now();
    for (r = 0; r < EVENTS / n; r++) {
        tp2p_monitor_reset(&m);
        for (i = 0; i < n; i++) {
            uint16_t e = sigma[i];
            __asm__ volatile("" : : "r"(&e) : "memory");
        }
    }
    t1 = counter_now();
    base = counter_insns(c, t0, t1);
    report_per_event("cmonitor advance_called", total, base, (uint32_t)(EVENTS / n * n));
}

int main(void) {
    counter c;
    tp2p_task task;
    tp2p_monitor m;
    uint16_t sigma[TP2P_MAX_SEQUENCE], n, off, i;
    uint32_t result, stack;
    counter_start(&c);
    if (tp2p_task_load(&task, host_wfa, BLOB_LEN(host_wfa)) != TP2P_OK ||
        tp2p_monitor_init(&m, &task) != TP2P_OK ||
        tp2p_task_event(&task, "drop_box", 8, &off) != TP2P_OK)
        return 1;
    n = sigma_of(&m, sigma);

    event_mix(sigma, n, tp2p_task_n_events(&task));
    report_per_event("cmonitor mix_called", time_steps(&c, &m, events, EVENTS),
                     base_loop(&c, events, EVENTS), EVENTS);
    for (i = 0; i < EVENTS; i++) events[i] = TP2P_EPSILON;
    report_per_event("cmonitor epsilon_called", time_steps(&c, &m, events, EVENTS),
                     base_loop(&c, events, EVENTS), EVENTS);
    /* Off-task: an event that is never the next one (not in sigma_max at all). */
    for (i = 0; i < EVENTS; i++) events[i] = off;
    report_per_event("cmonitor offtask_called", time_steps(&c, &m, events, EVENTS),
                     base_loop(&c, events, EVENTS), EVENTS);
    report_advances(&c);

    stack = stack_peak(workload, &result);
    put_str("FOOTPRINT cmonitor stack=");
    put_uint(stack);
    put_str(" check=");
    put_uint(result);
    put_str("\n");
    return result == 14 ? 0 : 1;
}
