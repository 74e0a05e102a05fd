//! The on-target checks (`tests/shared/target_checks.rs`), run on the host. The same file runs
//! on Cortex-M4F/M3/M0 boards under QEMU through `scripts/embedded-check`, with the task file
//! compiled by the `tp2p` binary from the same constants.

#[path = "../shared/target_checks.rs"]
mod target_checks;

use target_checks::{CHECKS, HOST_EXTRA, HOST_PROGRESS, HOST_SEQUENCE, HOST_STATIONARY, Inputs};
use tp2p_monitor::Params;
use tp2p_task::compile;

#[test]
fn the_on_target_checks_pass_on_the_host() {
    let golden =
        std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/example2.wfa")).unwrap();
    let names: Vec<String> = HOST_SEQUENCE.iter().map(|s| (*s).to_owned()).collect();
    let extra: Vec<String> = HOST_EXTRA.iter().map(|s| (*s).to_owned()).collect();
    let params = Params::new(HOST_PROGRESS, HOST_STATIONARY).unwrap();
    let host = compile(&names, &extra, params).unwrap().to_bytes().unwrap();
    let inputs = Inputs {
        golden: &golden,
        host: &host,
    };
    let failed: Vec<String> = CHECKS
        .iter()
        .filter_map(|(name, check)| check(&inputs).err().map(|e| format!("{name}: {e}")))
        .collect();
    assert!(failed.is_empty(), "failed checks:\n{}", failed.join("\n"));
    assert_eq!(CHECKS.len(), 14);
}
