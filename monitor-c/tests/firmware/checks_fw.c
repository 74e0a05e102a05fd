/*
 * The C API's checks (../c/checks.c, the same file the host suite runs under the sanitizers) on
 * a Cortex-M board under QEMU: one line per check; the semihosting exit status is 0 only if
 * every check passed. Built and run by scripts/embedded-check.
 */
#include "../c/checks.h"
#include "blobs.h"
#include "harness.h"

static void report(const char *name, const char *failure) {
    put_str("test ");
    put_str(name);
    if (failure) {
        put_str(" ... FAILED: ");
        put_str(failure);
        put_str("\n");
    } else {
        put_str(" ... ok\n");
    }
}

int main(void) {
    checks_inputs in;
    int failed;
    in.golden = golden_wfa;
    in.golden_len = BLOB_LEN(golden_wfa);
    in.host = host_wfa;
    in.host_len = BLOB_LEN(host_wfa);
    failed = checks_run(&in, report);
    put_str(TP2P_TARGET_NAME " (C) on target: ");
    put_uint((uint32_t)(checks_count() - failed));
    put_str(" passed, ");
    put_uint((uint32_t)failed);
    put_str(" failed\n");
    return failed;
}
