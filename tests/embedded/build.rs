//! Picks the memory map for the board the target runs on, and embeds the task file the host
//! compiled (`TP2P_HOST_WFA`, set by scripts/embedded-check).

use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let target = env::var("TARGET").unwrap_or_default();
    let microbit =
        target.starts_with("thumbv6m") && env::var_os("CARGO_FEATURE_MPS2_RAM").is_none();
    // micro:bit (nRF51822, Cortex-M0): 256 KiB flash, 16 KiB RAM. MPS2 AN385/AN386 have 4 MiB
    // of each; we link for an MCU-sized 512 KiB / 128 KiB.
    let (flash_k, ram_k) = if microbit { (256, 16) } else { (512, 128) };
    fs::write(
        out.join("memory.x"),
        format!(
            "MEMORY\n{{\n  FLASH : ORIGIN = 0x00000000, LENGTH = {flash_k}K\n  RAM : ORIGIN = 0x20000000, LENGTH = {ram_k}K\n}}\n"
        ),
    )
    .expect("write memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-env=TP2P_TARGET_NAME={target}");
    println!("cargo:rerun-if-changed=build.rs");

    println!("cargo:rerun-if-env-changed=TP2P_HOST_WFA");
    let host = env::var_os("TP2P_HOST_WFA").unwrap_or_else(|| {
        panic!("TP2P_HOST_WFA is not set: run scripts/embedded-check, which compiles it with `tp2p compile`")
    });
    println!("cargo:rerun-if-changed={}", PathBuf::from(&host).display());
    fs::copy(&host, out.join("host.wfa")).unwrap_or_else(|e| {
        panic!(
            "cannot read TP2P_HOST_WFA={}: {e}",
            PathBuf::from(&host).display()
        )
    });
}
