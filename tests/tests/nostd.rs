//! Builds and runs `nostd-check/`, a freestanding `#![no_std]` binary with its own `_start` and
//! panic handler, linked with `-nostdlib`. It fails to link if any dependency of tp2p-monitor
//! pulls in std (`duplicate lang item panic_impl`) or alloc ("no global memory allocator"), and
//! exits 0 only if the paper's Example 2 scores come out right on it.

use std::path::Path;
use std::process::Command;

#[test]
fn monitor_links_and_runs_without_std_or_alloc() {
    if !cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        eprintln!("skipped: the freestanding check targets x86_64 Linux");
        return;
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../nostd-check");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    // The check's own .cargo/config.toml (target and link flags) is found from its directory.
    let out = Command::new(cargo)
        .args(["build", "--release", "--quiet"])
        .current_dir(&dir)
        .env("CARGO_TARGET_DIR", dir.join("target"))
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .output()
        .expect("run cargo");
    assert!(
        out.status.success(),
        "freestanding build failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bin = dir.join("target/x86_64-unknown-linux-gnu/release/tp2p-nostd-check");
    let status = Command::new(&bin)
        .status()
        .expect("run the freestanding binary");
    assert_eq!(
        status.code(),
        Some(0),
        "Example 2 checks failed on the no_std binary"
    );
}
