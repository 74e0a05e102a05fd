/* Footprint baseline of the C firmware: startup, semihosting output and the measuring harness,
 * no monitor. The C rows of the footprint table are relative to this program. */
#include "harness.h"

static uint16_t events[EVENTS];

__attribute__((noinline)) static uint32_t workload(void) { return 0; }

/* The empty timed loop: reads each event as the measured loops do. */
__attribute__((noinline)) uint32_t base_loop(const counter *c, const uint16_t *ev, int n) {
    uint32_t t0 = counter_now(), t1;
    int i;
    for (i = 0; i < n; i++) {
        uint16_t e = ev[i];
        /* As tests/embedded's base_loop, whose black_box(e) keeps each event in memory. */
        __asm__ volatile("" : : "r"(&e) : "memory");
    }
    t1 = counter_now();
    return counter_insns(c, t0, t1);
}

int main(void) {
    counter c;
    uint32_t r, stack, base;
    counter_start(&c);
    base = base_loop(&c, events, EVENTS);
    stack = stack_peak(workload, &r);
    put_str("FOOTPRINT cbase per_tick_x100=");
    put_uint(counter_per_tick_x100(&c));
    put_str(" loop=");
    put_uint(base);
    put_str(" stack=");
    put_uint(stack);
    put_str("\n");
    return counter_per_tick_x100(&c) > 0 ? 0 : 1;
}
