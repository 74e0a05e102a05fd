//! The monitor's checks (`tests/shared/target_checks.rs`, the same file the host test runs) on
//! a Cortex-M board under QEMU. Prints one line per check; the semihosting exit status is 0 only
//! if every check passed. Run through `scripts/embedded-check`.
#![no_std]
#![no_main]

#[path = "../../shared/target_checks.rs"]
mod target_checks;

use target_checks::{CHECKS, Inputs};
use tp2p_embedded_tests::{exit, hprintln};

/// The paper's Example 2, as committed (golden bytes of docs/format.md).
static GOLDEN: &[u8] = include_bytes!("../../../docs/example2.wfa");
/// Compiled by `tp2p compile` in this run of scripts/embedded-check.
static HOST: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/host.wfa"));

#[cortex_m_rt::entry]
fn main() -> ! {
    let inputs = Inputs {
        golden: core::hint::black_box(GOLDEN),
        host: core::hint::black_box(HOST),
    };
    let mut failed = 0u32;
    for (name, check) in CHECKS {
        match check(&inputs) {
            Ok(()) => hprintln!("test {name} ... ok"),
            Err(what) => {
                failed += 1;
                hprintln!("test {name} ... FAILED: {what}");
            }
        }
    }
    hprintln!(
        "{} on target: {} passed, {failed} failed",
        env!("TP2P_TARGET_NAME"),
        CHECKS.len() as u32 - failed
    );
    exit(failed == 0)
}
