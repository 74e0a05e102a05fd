/*
 * The bare-metal harness of the C firmware (as tests/embedded/src/lib.rs is the Rust one's):
 * startup, semihosting output and exit status, stack painting, and instruction counting with
 * SysTick under QEMU -icount shift=0 (one guest instruction per nanosecond of virtual time; not
 * cycles on hardware).
 */
#ifndef TP2P_FW_HARNESS_H
#define TP2P_FW_HARNESS_H

#include <stdint.h>

/* Writes a NUL-terminated string to the host's stdout (semihosting SYS_WRITE0). */
void put_str(const char *s);
/* Writes an unsigned decimal number. */
void put_uint(uint32_t v);
/* Ends the QEMU run: exit status 0 if ok, 1 otherwise. */
void exit_qemu(int ok) __attribute__((noreturn));

/* SysTick free-running from the core clock, calibrated against a loop of known length. */
typedef struct {
    uint32_t cal_insns;
    uint32_t cal_ticks;
} counter;

void counter_start(counter *c);
/* Instructions per tick found by calibration, in hundredths. */
uint32_t counter_per_tick_x100(const counter *c);
/* The current SysTick value (counts down). */
static inline uint32_t counter_now(void) { return *(volatile uint32_t *)0xE000E018u; }
/* Guest instructions between two counter_now() readings. */
uint32_t counter_insns(const counter *c, uint32_t t0, uint32_t t1);

/* Events per timed loop. */
#define EVENTS 1024

/* Prints "FOOTPRINT <name>=<hundredths>": instructions per event of `total` over `events`
 * events minus the empty loop's `base`. */
void report_per_event(const char *name, uint32_t total, uint32_t base, uint32_t events);

/* Peak stack (bytes) used by f(), by painting the free stack first; f's result in *result. */
uint32_t stack_peak(uint32_t (*f)(void), uint32_t *result);

#endif
