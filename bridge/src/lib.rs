//! # tp2p-bridge
//!
//! A task's events and progress across machines: the monitor daemon's iceoryx2 services
//! (`tp2p-ipc`, contract in `docs/ipc.md`) bridged to [Zenoh](https://zenoh.io), the pub/sub
//! engine of ROS 2's `rmw_zenoh`, so that a trainer, logger or dashboard on another host reads
//! the progress of a monitor that runs on the robot, and an emitter there drives it.
//!
//! For a task `<task>` the bridge
//! - publishes every progress of `tp2p/<task>/progress` on the Zenoh key `tp2p/<task>/progress`;
//! - publishes every event of `tp2p/<task>/events` on the key `tp2p/<task>/events`, except the
//!   ones it forwarded itself (no echo);
//! - forwards events published on `tp2p/<task>/events` by other Zenoh sessions into the local
//!   events service, where the daemon steps on them (their own `seq`, unchanged).
//!
//! Payloads are the contract's `repr(C)` bytes ([`tp2p_ipc::Event::to_bytes`],
//! [`Progress::to_bytes`]), so any Zenoh client reads them. Publications are reliable with
//! blocking congestion control: nothing is dropped while both ends run. A bridge that starts
//! after a previous bridge for the task died (its marker, [`Role::Bridge`], was left
//! non-empty) sets [`flags::BRIDGE_RESTARTED`] on all the progress it forwards, as the daemon
//! sets `RESTARTED` after its own crash.
//!
//! Zenoh is configured with explicit endpoints only: multicast scouting and gossip are off
//! ([`zenoh_config`]), so the bridge never sends a packet anywhere it was not told to.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock, mpsc};
use std::time::Duration;

use tp2p_ipc::daemon::{DaemonError, Marker, Role};
use tp2p_ipc::{IpcError, Node, Progress, Task, ThreadSafe, Wait, flags};

mod link;

pub use link::{EventsIn, Link};
pub use zenoh::config::EndPoint;

/// How often the bridge's loops look at the stop flag.
const TICK: Duration = Duration::from_millis(50);

/// Errors of the bridge.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BridgeError {
    /// An endpoint that Zenoh cannot parse, or of a transport this build lacks.
    #[error("invalid Zenoh endpoint {endpoint:?}: {reason}")]
    Endpoint {
        /// What was given.
        endpoint: String,
        /// Why it was refused.
        reason: String,
    },
    /// Neither an endpoint to listen on nor one to connect to.
    #[error("no Zenoh endpoint: give at least one to listen on or to connect to")]
    NoEndpoint,
    /// The Zenoh configuration could not be built.
    #[error("cannot configure Zenoh ({key})")]
    Config {
        /// The configuration key.
        key: &'static str,
        /// Zenoh's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The Zenoh session could not be opened (an address not on this host, a port in use,
    /// nothing to connect to) or a publisher or subscriber declared.
    #[error("cannot {what}")]
    Zenoh {
        /// What failed.
        what: String,
        /// Zenoh's error.
        #[source]
        source: zenoh::Error,
    },
    /// The local iceoryx2 side.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The bridge's lock and restart marker.
    #[error(transparent)]
    Marker(#[from] DaemonError),
    /// A bridge thread panicked (a bug).
    #[error("a bridge thread panicked")]
    Panicked,
}

impl tp2p_fault::Classify for BridgeError {
    fn fault(&self) -> tp2p_fault::Fault {
        use tp2p_fault::Fault;
        match self {
            Self::Endpoint { .. } | Self::NoEndpoint | Self::Config { .. } => Fault::Input,
            Self::Ipc(e) => e.fault(),
            Self::Marker(e) => e.fault(),
            // A port in use, nothing to connect to, a bug: the run's, as for the daemon.
            Self::Zenoh { .. } | Self::Panicked => Fault::Run,
        }
    }
}

/// A Zenoh endpoint checked up front: `tcp/<address>:<port>` (this build has TCP only).
///
/// # Errors
/// [`BridgeError::Endpoint`].
pub fn endpoint(s: &str) -> Result<EndPoint, BridgeError> {
    let refuse = |reason: String| BridgeError::Endpoint {
        endpoint: s.to_owned(),
        reason,
    };
    let e: EndPoint = s.parse().map_err(|e: zenoh::Error| refuse(e.to_string()))?;
    if e.protocol().as_str() == "tcp" {
        Ok(e)
    } else {
        Err(refuse(format!(
            "transport {:?} is not built in; use tcp/ADDRESS:PORT",
            e.protocol().as_str()
        )))
    }
}

/// The Zenoh key of `task`'s events, `tp2p/<task>/events` (the iceoryx2 service's name).
pub fn events_key(task: &Task) -> String {
    task.events_service()
}

/// The Zenoh key of `task`'s progress, `tp2p/<task>/progress`.
pub fn progress_key(task: &Task) -> String {
    task.progress_service()
}

/// The Zenoh thread layout the bridge runs with unless the environment names one: Zenoh's
/// receive, accept and network runtimes handed over to its one application worker, the
/// transmit runtime (keep-alives) on its own. Zenoh reads it from `ZENOH_RUNTIME` (RON) when
/// the process opens its first session, and has no other way to take it. By default a process
/// has six Zenoh workers (two receive), and a message handed between workers on two cores
/// pays a cross-core wake-up. Measured on 2 cores (docs/zenoh.md, "Zenoh's thread layout"), bridged
/// event -> progress p50 over 5 alternating pairs: 92-97 µs against 116-162 µs with Zenoh's
/// default layout when the daemon busy-polls, 279-311 µs against 258-426 µs when it does not.
pub const ZENOH_RUNTIME: &str = "(rx: (handover: app), acc: (handover: app), net: (handover: app))";

/// The environment variable Zenoh reads its thread layout from ([`ZENOH_RUNTIME`]).
pub const ZENOH_RUNTIME_ENV: &str = "ZENOH_RUNTIME";

/// A peer configuration that listens on `listen` and connects to `connect`, nothing else:
/// multicast scouting and gossip off, so no traffic goes anywhere not named. A connect
/// endpoint that is not up yet is retried in the background. The transport is Zenoh's
/// low-latency one (quality of service off), used with peers that ask for it too (`tp2p.ipc.zenoh_config`).
///
/// # Errors
/// [`BridgeError::NoEndpoint`] if both lists are empty; [`BridgeError::Config`].
pub fn zenoh_config(
    listen: &[EndPoint],
    connect: &[EndPoint],
) -> Result<zenoh::Config, BridgeError> {
    if listen.is_empty() && connect.is_empty() {
        return Err(BridgeError::NoEndpoint);
    }
    let list = |v: &[EndPoint]| {
        let quoted: Vec<String> = v.iter().map(|e| format!("{:?}", e.as_str())).collect();
        format!("[{}]", quoted.join(","))
    };
    let mut c = zenoh::Config::default();
    let settings = [
        ("mode", "\"peer\"".to_owned()),
        ("listen/endpoints", list(listen)),
        ("connect/endpoints", list(connect)),
        // Start even if a peer is down, and keep trying (a robot boots before the laptop).
        ("connect/exit_on_failure", "false".to_owned()),
        ("connect/timeout_ms", "0".to_owned()),
        ("scouting/multicast/enabled", "false".to_owned()),
        ("scouting/gossip/enabled", "false".to_owned()),
        // Zenoh's low-latency transport writes a message to the socket in the thread that puts
        // it (the default one queues it for a transmit task: a thread wake-up per message). It
        // needs QoS off; a peer without both falls back to the default transport.
        ("transport/unicast/lowlatency", "true".to_owned()),
        ("transport/unicast/qos/enabled", "false".to_owned()),
    ];
    for (key, value) in settings {
        c.insert_json5(key, &value)
            .map_err(|e| BridgeError::Config {
                key,
                source: e.to_string().into(),
            })?;
    }
    Ok(c)
}

/// What to bridge.
#[derive(Debug, Clone)]
pub struct BridgeConfig {
    /// The task.
    pub task: Task,
    /// Endpoints to listen on.
    pub listen: Vec<EndPoint>,
    /// Endpoints to connect to.
    pub connect: Vec<EndPoint>,
    /// The iceoryx2 config of the task's processes (`None`: iceoryx2's global one).
    pub ipc: Option<tp2p_ipc::Config>,
}

/// What a bridge did; [`run`] returns it when it stops.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BridgeStats {
    /// Progress samples published on Zenoh.
    pub progress_out: u64,
    /// Local events published on Zenoh.
    pub events_out: u64,
    /// Zenoh events forwarded into the local events service.
    pub events_in: u64,
    /// Zenoh samples on the events key that were not 24 bytes (not forwarded).
    pub bad_events: u64,
    /// Whether this bridge found that its predecessor had died.
    pub restarted: bool,
}

#[derive(Default)]
struct Counters {
    progress_out: AtomicU64,
    events_out: AtomicU64,
    events_in: AtomicU64,
}

/// Stops the other threads when one of them ends, however it ends.
struct Quit<'a>(&'a AtomicBool);
impl Drop for Quit<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

fn zerr(what: impl Into<String>) -> impl FnOnce(zenoh::Error) -> BridgeError {
    let what = what.into();
    move |source| BridgeError::Zenoh { what, source }
}

fn node_name(config: &BridgeConfig, part: &str) -> String {
    format!("tp2p-bridge-{part}-{}", config.task)
}

fn node(config: &BridgeConfig, part: &str) -> Result<Node, IpcError> {
    let name = node_name(config, part);
    match &config.ipc {
        Some(c) => Node::with_config(&name, c),
        None => Node::new(&name),
    }
}

/// Runs the bridge until `stop` is set (or a part fails), then returns its counts. Calls
/// `ready` once the Zenoh session is open and every port exists.
///
/// # Errors
/// [`BridgeError`]: the marker (another bridge runs for the task), Zenoh, iceoryx2.
pub fn run(
    config: &BridgeConfig,
    stop: &AtomicBool,
    ready: impl FnOnce(&BridgeStats),
) -> Result<BridgeStats, BridgeError> {
    let main = node(config, "main")?;
    let root = std::path::PathBuf::from(main.config().global.root_path().to_string());
    let (marker, restarted) = Marker::acquire_as(&root, &config.task, Role::Bridge)?;
    let counters = Arc::new(Counters::default());
    // A start that fails serves nothing: the next bridge must not read it as a crash.
    let (marker, (inbound, link)) = marker.start(restarted, || {
        let link = Link::open(&config.task, &config.listen, &config.connect)?;
        Ok::<_, BridgeError>((Inbound::declare(config, &link, &counters)?, link))
    })?;
    let quit = AtomicBool::new(false);
    let done = || stop.load(Ordering::Relaxed) || quit.load(Ordering::Relaxed) || inbound.failed();
    let (up_tx, up_rx) = mpsc::channel::<()>();
    let (quit, l, done, own) = (&quit, &link, &done, inbound.id);
    let result = std::thread::scope(|s| {
        let (tx, c) = (up_tx.clone(), &*counters);
        let events = s.spawn(move || {
            let _q = Quit(quit);
            // Without the inbound publisher's id every forwarded event would come back out.
            publish_events(config, l, c, done, own, move || {
                let _ = tx.send(());
            })
        });
        let (tx, c) = (up_tx, &*counters);
        let progress = s.spawn(move || {
            let _q = Quit(quit);
            publish_progress(config, l, c, done, restarted, move || {
                let _ = tx.send(());
            })
        });
        let parts = [events, progress];
        // Both up (or one failed and dropped its sender).
        if up_rx.iter().take(parts.len()).count() == parts.len() {
            ready(&BridgeStats {
                restarted,
                ..BridgeStats::default()
            });
        }
        parts
            .into_iter()
            .map(|h| h.join().unwrap_or(Err(BridgeError::Panicked)))
            .collect::<Result<Vec<()>, _>>()
    });
    let forwarded = inbound.close();
    let stats = BridgeStats {
        progress_out: counters.progress_out.load(Ordering::Relaxed),
        events_out: counters.events_out.load(Ordering::Relaxed),
        events_in: counters.events_in.load(Ordering::Relaxed),
        bad_events: forwarded.as_ref().map_or(0, |n| *n),
        restarted,
    };
    let closed = link.close();
    forwarded?;
    result?;
    closed?;
    marker.release()?;
    Ok(stats)
}

/// Zenoh events from other sessions → the local events service, sent from inside Zenoh's
/// receive callback: no channel and no thread of ours between the socket and the daemon (the
/// port is [`ThreadSafe`] for that). A failed send stops the bridge.
struct Inbound {
    events: EventsIn,
    failure: Arc<OnceLock<IpcError>>,
    /// The iceoryx2 id of the publisher, whose events the outbound side skips.
    id: u128,
    _node: Node<ThreadSafe>,
}

impl Inbound {
    fn declare(
        config: &BridgeConfig,
        link: &Link,
        counters: &Arc<Counters>,
    ) -> Result<Self, BridgeError> {
        let node = Node::thread_safe(&node_name(config, "in"), config.ipc.as_ref())?;
        let publisher = node.event_publisher(&config.task)?;
        let id = publisher.id();
        let failure = Arc::new(OnceLock::new());
        let (fail, counters) = (Arc::clone(&failure), Arc::clone(counters));
        let events = link.on_events(move |e| match publisher.send(e) {
            Ok(_) => {
                counters.events_in.fetch_add(1, Ordering::Relaxed);
            }
            Err(err) => {
                let _ = fail.set(err);
            }
        })?;
        Ok(Self {
            events,
            failure,
            id,
            _node: node,
        })
    }

    fn failed(&self) -> bool {
        self.failure.get().is_some()
    }

    /// Stops forwarding; the first failure, if any, or the count of malformed samples.
    fn close(self) -> Result<u64, BridgeError> {
        let undeclared = self.events.close();
        if let Some(e) = Arc::into_inner(self.failure).and_then(OnceLock::into_inner) {
            return Err(e.into());
        }
        undeclared
    }
}

/// Local events (not forwarded by this bridge) → Zenoh.
fn publish_events(
    config: &BridgeConfig,
    link: &Link,
    counters: &Counters,
    done: &dyn Fn() -> bool,
    own: u128,
    up: impl FnOnce(),
) -> Result<(), BridgeError> {
    let node = node(config, "events")?;
    let sub = node.event_subscriber(&config.task, Wait::Adaptive)?;
    up();
    while !done() {
        let Some(r) = sub.recv_timeout(TICK)? else {
            continue;
        };
        if r.publisher == own {
            continue;
        }
        link.publish_event(&r.value)?;
        counters.events_out.fetch_add(1, Ordering::Relaxed);
    }
    Ok(())
}

/// The daemon's progress → Zenoh, flagged when this bridge restarted after a crash.
fn publish_progress(
    config: &BridgeConfig,
    link: &Link,
    counters: &Counters,
    done: &dyn Fn() -> bool,
    restarted: bool,
    up: impl FnOnce(),
) -> Result<(), BridgeError> {
    let node = node(config, "progress")?;
    let sub = node.progress_subscriber(&config.task, Wait::Adaptive)?;
    let mark = if restarted {
        flags::BRIDGE_RESTARTED
    } else {
        0
    };
    up();
    while !done() {
        let Some(r) = sub.recv_timeout(TICK)? else {
            continue;
        };
        let p = Progress {
            flags: r.value.flags | mark,
            ..r.value
        };
        link.publish_progress(&p)?;
        counters.progress_out.fetch_add(1, Ordering::Relaxed);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_tcp_and_checked() {
        assert_eq!(
            endpoint("tcp/10.0.0.1:7447").unwrap().as_str(),
            "tcp/10.0.0.1:7447"
        );
        for bad in ["10.0.0.1:7447", "udp/10.0.0.1:7447", "tcp", ""] {
            assert!(
                matches!(endpoint(bad), Err(BridgeError::Endpoint { .. })),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn the_config_names_every_endpoint_and_scouts_nothing() {
        assert!(matches!(
            zenoh_config(&[], &[]),
            Err(BridgeError::NoEndpoint)
        ));
        let c = zenoh_config(&[endpoint("tcp/127.0.0.1:7447").unwrap()], &[]).unwrap();
        let get = |k: &str| c.get_json(k).unwrap();
        assert_eq!(get("scouting/multicast/enabled"), "false");
        assert_eq!(get("scouting/gossip/enabled"), "false");
        assert_eq!(get("mode"), "\"peer\"");
        assert_eq!(get("listen/endpoints"), r#"["tcp/127.0.0.1:7447"]"#);
        assert_eq!(get("connect/endpoints"), "[]");
        assert_eq!(get("transport/unicast/lowlatency"), "true");
        assert_eq!(get("transport/unicast/qos/enabled"), "false");
    }

    #[test]
    fn keys_are_the_service_names() {
        let t = Task::new("kitchen").unwrap();
        assert_eq!(events_key(&t), "tp2p/kitchen/events");
        assert_eq!(progress_key(&t), "tp2p/kitchen/progress");
    }
}
