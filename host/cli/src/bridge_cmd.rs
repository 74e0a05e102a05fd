//! `tp2p bridge`: a task's events and progress over Zenoh, so a laptop reads the progress of a
//! robot's monitor and drives it from there. Flags and messages only; the bridge is
//! [`tp2p_bridge`] and the setup is `docs/zenoh.md`.

// Doc comments on the clap types are the `--help` text, where backticks would show literally.
#![allow(clippy::doc_markdown)]

use std::io::Write;

use clap::{ArgGroup, Args};
use tp2p_bridge::{BridgeConfig, EndPoint};

use crate::commands::line as say;

/// `tp2p bridge --task NAME (--zenoh-listen ENDPOINT | --zenoh-connect ENDPOINT)...`.
#[derive(Debug, Clone, Args)]
#[command(group(
    ArgGroup::new("endpoints")
        .required(true)
        .multiple(true)
        .args(["zenoh_listen", "zenoh_connect"])
))]
pub struct BridgeArgs {
    /// Task name: bridges tp2p/NAME/events and tp2p/NAME/progress to the Zenoh keys of the
    /// same names.
    #[arg(long, value_name = "NAME", default_value = tp2p_ipc::DEFAULT_TASK)]
    pub task: String,
    /// Listen for Zenoh peers on this endpoint, e.g. tcp/192.168.1.20:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT", value_parser = parse_endpoint)]
    pub zenoh_listen: Vec<EndPoint>,
    /// Connect to a Zenoh peer or router at this endpoint (repeatable; retried until it is up).
    #[arg(long, value_name = "ENDPOINT", value_parser = parse_endpoint)]
    pub zenoh_connect: Vec<EndPoint>,
}

fn parse_endpoint(s: &str) -> Result<EndPoint, String> {
    tp2p_bridge::endpoint(s).map_err(|e| e.to_string())
}

fn names(v: &[EndPoint]) -> String {
    v.iter().map(EndPoint::as_str).collect::<Vec<_>>().join(" ")
}

/// `tp2p bridge`: runs until SIGINT or SIGTERM, then prints its counts on stderr.
///
/// # Errors
/// Bad task name (exit 2); Zenoh, iceoryx2, a second bridge for the task (exit 1).
pub(crate) fn bridge(args: &BridgeArgs, err: &mut dyn Write) -> anyhow::Result<()> {
    let task = crate::ipc_cmd::task_name(&args.task)?;
    let config = BridgeConfig {
        task,
        listen: args.zenoh_listen.clone(),
        connect: args.zenoh_connect.clone(),
        ipc: None,
    };
    let t = &config.task;
    let mut announced = Ok(());
    let stats = tp2p_bridge::run(&config, crate::ipc_cmd::stop_flag(), |s| {
        announced = say(
            err,
            &format!(
                "tp2p bridge: task {t}: {} and {} <-> Zenoh (listen [{}], connect [{}]; \
                 scouting off){}",
                t.progress_service(),
                t.events_service(),
                names(&config.listen),
                names(&config.connect),
                if s.restarted {
                    "; the previous bridge of this task died: progress is flagged bridge-restarted"
                } else {
                    ""
                }
            ),
        );
    })?;
    announced?;
    say(
        err,
        &format!(
            "tp2p bridge: stopped: {} progress and {} events published on Zenoh, {} events \
             forwarded to the monitor, {} malformed events dropped{}",
            stats.progress_out,
            stats.events_out,
            stats.events_in,
            stats.bad_events,
            if stats.restarted { ", restarted" } else { "" }
        ),
    )
}
