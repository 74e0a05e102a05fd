/*
 * The checks of the C API that run both on the host (tests/c/test_host.c, under AddressSanitizer
 * and UndefinedBehaviorSanitizer) and on Cortex-M boards under QEMU (tests/firmware/checks_fw.c,
 * via scripts/embedded-check): one file, so the two cannot drift. The same ground as the Rust
 * monitor's tests/shared/target_checks.rs, through the C API. No allocation, no stdio.
 */
#ifndef TP2P_CHECKS_H
#define TP2P_CHECKS_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    /* docs/example2.wfa: the paper's Example 2 (golden bytes of docs/format.md). */
    const uint8_t *golden;
    size_t golden_len;
    /* The output of `tp2p compile --sequence pickup_key,open_door,close_door,drop_key,pickup_box
     * --events pickup_ball,drop_box --progress 1.5 --stationary 0.5`. */
    const uint8_t *host;
    size_t host_len;
} checks_inputs;

/* Called once per check: failure is NULL when it passed, else what went wrong. */
typedef void (*checks_report)(const char *name, const char *failure);

/* Runs every check; returns the number that failed. */
int checks_run(const checks_inputs *in, checks_report report);

/* The number of checks checks_run runs. */
int checks_count(void);

#endif
