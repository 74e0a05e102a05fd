//! `tp2p bridge`: a task's events and progress over Zenoh, so a laptop reads the progress of a
//! robot's monitor and drives it from there. Flags and messages only; the bridge is
//! [`tp2p_bridge`] and the setup is `docs/zenoh.md`.

// Doc comments on the clap types are the `--help` text, where backticks would show literally.
#![allow(clippy::doc_markdown)]

use std::io::Write;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

use clap::{ArgGroup, Args};
use tp2p_bridge::{BridgeConfig, EndPoint, EventsIn, Link};
use tp2p_ipc::daemon::{Marker, Role};
use tp2p_ipc::{Event, Progress, Task, flags};

use crate::commands::line as say;
use crate::ipc_cmd::{Core, lock};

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
    /// Where to reach Zenoh peers.
    #[command(flatten)]
    pub zenoh: ZenohEndpoints,
}

/// `--zenoh-listen` / `--zenoh-connect`, for `tp2p bridge` and `tp2p monitor`.
#[derive(Debug, Clone, Default, Args)]
pub struct ZenohEndpoints {
    /// Listen for Zenoh peers on this endpoint, e.g. tcp/192.168.1.20:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT", value_parser = parse_endpoint)]
    pub zenoh_listen: Vec<EndPoint>,
    /// Connect to a Zenoh peer or router at this endpoint (repeatable; retried until it is up).
    #[arg(long, value_name = "ENDPOINT", value_parser = parse_endpoint)]
    pub zenoh_connect: Vec<EndPoint>,
}

impl ZenohEndpoints {
    /// Whether any endpoint was given.
    pub fn any(&self) -> bool {
        !(self.zenoh_listen.is_empty() && self.zenoh_connect.is_empty())
    }

    /// "listen [..], connect [..]; scouting off", for the start-up line.
    pub(crate) fn describe(&self) -> String {
        format!(
            "listen [{}], connect [{}]; scouting off",
            names(&self.zenoh_listen),
            names(&self.zenoh_connect)
        )
    }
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
        listen: args.zenoh.zenoh_listen.clone(),
        connect: args.zenoh.zenoh_connect.clone(),
        ipc: None,
    };
    let t = &config.task;
    let mut announced = Ok(());
    let stats = tp2p_bridge::run(&config, crate::ipc_cmd::stop_flag(), |s| {
        announced = say(
            err,
            &format!(
                "tp2p bridge: task {t}: {} and {} <-> Zenoh ({}){}",
                t.progress_service(),
                t.events_service(),
                args.zenoh.describe(),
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

/// Events from Zenoh reach the daemon's per-publisher `seq` check under this one id, as the
/// bridge forwards them all through its one iceoryx2 publisher (so: one remote emitter per
/// task, docs/zenoh.md).
pub(crate) const ZENOH_PUBLISHER: u128 = u128::MAX;

/// The Zenoh publisher of a monitor's progress, inside its [`Core`] (so that it publishes
/// under the core's lock, in the same order as iceoryx2).
pub(crate) struct Outbound {
    link: Arc<Link>,
    /// `BRIDGE_RESTARTED` if the bridge marker said its predecessor died, else 0.
    mark: u16,
}

impl Outbound {
    pub(crate) fn progress(&self, p: &Progress) -> anyhow::Result<()> {
        let p = Progress {
            flags: p.flags | self.mark,
            ..*p
        };
        Ok(self.link.publish_progress(&p)?)
    }
}

/// What [`Served::start`] opens: the session, the callback and where it puts its failure.
type Serving = (Arc<Link>, EventsIn, Arc<OnceLock<anyhow::Error>>);

/// Opens the session, puts its publisher into the core and steps Zenoh's events in its
/// receive callback.
fn serve(
    endpoints: &ZenohEndpoints,
    task: &Task,
    core: &Arc<Mutex<Core>>,
    restarted: bool,
) -> anyhow::Result<Serving> {
    let link = Arc::new(Link::open(
        task,
        &endpoints.zenoh_listen,
        &endpoints.zenoh_connect,
    )?);
    let mark = if restarted {
        flags::BRIDGE_RESTARTED
    } else {
        0
    };
    let link2 = Arc::clone(&link);
    lock(core)?.zenoh = Some(Outbound { link: link2, mark });
    let failure = Arc::new(OnceLock::new());
    let (fail, core) = (Arc::clone(&failure), Arc::clone(core));
    let events = link.on_events(move |e| {
        if let Err(x) = lock(&core).and_then(|mut c| c.step(&e, ZENOH_PUBLISHER)) {
            let _ = fail.set(x);
        }
    })?;
    Ok((link, events, failure))
}

/// `tp2p monitor --zenoh-listen/--zenoh-connect`: the task served on Zenoh from the monitor's
/// process, as `tp2p bridge` serves it (same keys, payloads, configuration and marker, so a
/// bridge for the same task is refused), but remote events are stepped inside Zenoh's
/// receive callback and the progress goes out from whichever thread stepped it.
pub(crate) struct Served {
    inner: Option<ServedLink>,
}

struct ServedLink {
    link: Arc<Link>,
    events: EventsIn,
    failure: Arc<OnceLock<anyhow::Error>>,
    marker: Marker,
    endpoints: ZenohEndpoints,
    task: Task,
    restarted: bool,
}

impl Served {
    /// Nothing without endpoints; else the session, the marker and the callback.
    pub(crate) fn start(
        endpoints: &ZenohEndpoints,
        task: &Task,
        root: &Path,
        core: &Arc<Mutex<Core>>,
    ) -> anyhow::Result<Self> {
        if !endpoints.any() {
            return Ok(Self { inner: None });
        }
        let (marker, restarted) = Marker::acquire_as(root, task, Role::Bridge)?;
        // A start that fails serves nothing: the next one must not read it as a crash.
        let (marker, (link, events, failure)) =
            marker.start(restarted, || serve(endpoints, task, core, restarted))?;
        Ok(Self {
            inner: Some(ServedLink {
                link,
                events,
                failure,
                marker,
                endpoints: endpoints.clone(),
                task: task.clone(),
                restarted,
            }),
        })
    }

    /// For the start-up line: where Zenoh is served, if it is.
    pub(crate) fn describe(&self) -> String {
        self.inner.as_ref().map_or_else(String::new, |s| {
            format!(
                "; Zenoh: {} and {} ({}){}",
                tp2p_bridge::progress_key(&s.task),
                tp2p_bridge::events_key(&s.task),
                s.endpoints.describe(),
                if s.restarted {
                    "; the previous bridge of this task died: progress on Zenoh is flagged \
                     bridge-restarted"
                } else {
                    ""
                }
            )
        })
    }

    /// Whether stepping an event from Zenoh failed (the monitor then stops with the error).
    pub(crate) fn failed(&self) -> bool {
        self.inner
            .as_ref()
            .is_some_and(|s| s.failure.get().is_some())
    }

    /// Publishes a local event on Zenoh (as the bridge does), if served.
    pub(crate) fn event(&self, e: &Event) -> anyhow::Result<()> {
        if let Some(s) = &self.inner {
            s.link.publish_event(e)?;
        }
        Ok(())
    }

    /// Stops the callback, then closes the session; the callback's failure first, if any,
    /// else how many samples on the events key were not an event (`None`: not served).
    pub(crate) fn close(self, core: &Mutex<Core>) -> anyhow::Result<Option<u64>> {
        let Some(s) = self.inner else {
            return Ok(None);
        };
        let undeclared = s.events.close();
        lock(core)?.zenoh = None;
        if let Some(e) = Arc::into_inner(s.failure).and_then(OnceLock::into_inner) {
            return Err(e.context("stepping an event from Zenoh"));
        }
        let malformed = undeclared?;
        if let Some(link) = Arc::into_inner(s.link) {
            link.close()?;
        }
        s.marker.release()?;
        Ok(Some(malformed))
    }
}
