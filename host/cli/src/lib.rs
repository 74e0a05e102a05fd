//! # tp2p-cli: the `tp2p` command line
//!
//! Argument parsing ([`cli`]), output, exit codes ([`exit`]), progress bars and signals, over
//! the library crates: `tp2p-prefs` → `tp2p-bt` → `tp2p-task` → `tp2p-monitor` →
//! `tp2p-plan` / `tp2p-ipc`, `tp2p-label` (`tp2p label`, `tp2p label-study`, with the
//! terminal UI of `--tty`), `tp2p-learn` (`tp2p train`, `tp2p study`, `tp2p demo --slip`) and
//! `tp2p-pipeline` (Algorithm 1 end to end, which `tp2p demo` runs) and, with the default
//! feature `zenoh`, `tp2p-bridge` (`tp2p bridge`: events and progress across hosts).
//!
//! ```
//! use clap::Parser;
//! let cli = tp2p_cli::cli::Cli::try_parse_from(["tp2p", "demo", "--paper"])?;
//! let (mut out, mut err) = (Vec::new(), Vec::new());
//! cli.run(&mut out, &mut err)?;
//! assert!(String::from_utf8(out)?.starts_with("Paper Example 2"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#[cfg(feature = "zenoh")]
pub mod bridge_cmd;
pub mod cli;
pub mod commands;
pub mod demo;
pub mod exit;
pub mod ipc_cmd;
mod label_cmd;
mod label_study;
mod label_tty;
pub mod learn_cmd;
pub mod plan_cmd;
mod render;
