//! The `tp2p` command-line tool: parses arguments, runs [`tp2p_cli::cli::Cli::run`], prints
//! errors as `error: {:#}` chains and exits 0 (success, or stdout closed early), 1 (runtime
//! failure) or 2 (bad usage or bad input).

use std::io::{BufWriter, Write};
use std::process::ExitCode;

use clap::Parser;
use tp2p_cli::cli::Cli;
use tp2p_cli::exit::{Exit, Output, exit_code, is_broken_pipe};

fn main() -> ExitCode {
    // clap prints its own usage errors and exits with 2.
    let cli = Cli::parse();
    #[cfg(feature = "zenoh")]
    if matches!(
        cli.command,
        tp2p_cli::cli::Command::Bridge(_) | tp2p_cli::cli::Command::Monitor(_)
    ) {
        lean_zenoh_runtime();
    }
    let mut out = BufWriter::new(std::io::stdout().lock());
    let mut err = std::io::stderr();
    let result = cli
        .run(&mut out, &mut err)
        .and_then(|()| out.flush().map_err(|e| Output(e).into()));
    match result {
        Ok(()) => Exit::Success.into(),
        Err(e) if is_broken_pipe(&e) => Exit::Success.into(),
        Err(e) => {
            // Nothing more can be done if stderr is gone too.
            let _ = writeln!(err, "error: {e:#}");
            exit_code(&e).into()
        }
    }
}

/// Gives `tp2p bridge` and `tp2p monitor` (which serves Zenoh with `--zenoh-listen` or
/// `--zenoh-connect`) [`tp2p_bridge::ZENOH_RUNTIME`]'s thread layout unless the user set
/// `ZENOH_RUNTIME`: Zenoh takes it from the environment only, so it is set here, in the binary,
/// before any thread exists.
#[cfg(feature = "zenoh")]
fn lean_zenoh_runtime() {
    if std::env::var_os(tp2p_bridge::ZENOH_RUNTIME_ENV).is_none() {
        // SAFETY: only clap has run, and it starts no thread, so no other thread can read
        // the environment while it changes.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var(tp2p_bridge::ZENOH_RUNTIME_ENV, tp2p_bridge::ZENOH_RUNTIME);
        }
    }
}
