//! # tp2p-ipc
//!
//! Events in, progress out, between processes, over [iceoryx2] zero-copy shared memory.
//!
//! A task named `<task>` has two publish-subscribe services (the contract in `docs/ipc.md`):
//! - `tp2p/<task>/events` carries [`Event`]s (`tp2p.Event`, 24 bytes) from perception nodes,
//!   controllers or labellers to the monitor daemon (`tp2p monitor`);
//! - `tp2p/<task>/progress` carries [`Progress`] (`tp2p.Progress`, 48 bytes): the accepting
//!   monitor's state after each event (progress `k`, `ln f(w)` of Def. 4.3, the shaping term of
//!   Def. 4.7 or its potential-based variant) to trainers, loggers, UIs and supervisors.
//!
//! Each publish-subscribe service has an iceoryx2 *event* service of the same name: a
//! publisher notifies it after every sample, so a waiting subscriber can sleep in the kernel
//! until data arrives. [`Wait::Adaptive`] (the default) spins for [`ADAPTIVE_SPIN`] first, so
//! a prompt answer costs no wake-up; [`Wait::Blocking`] sleeps at once; [`Wait::BusyPoll`]
//! spins for the lowest latency. The progress service keeps a history of one sample, so a late joiner gets the
//! latest progress on connecting ([`Subscriber::latest`]).
//!
//! Publishers never wait for subscribers: a slow subscriber's buffer overflows and loses its
//! oldest samples (iceoryx2's safe overflow), which shows up as a gap in `seq`.
//!
//! ```no_run
//! use std::time::Duration;
//! use tp2p_ipc::{Node, Task, Wait};
//!
//! # fn main() -> Result<(), tp2p_ipc::IpcError> {
//! let task = Task::new("kitchen")?;
//! let node = Node::new("my-robot")?;
//! let mut events = node.event_publisher(&task)?;
//! let progress = node.progress_subscriber(&task, Wait::Blocking)?;
//! events.emit(0)?; // vocabulary id 0
//! if let Some(p) = progress.recv_timeout(Duration::from_secs(1))? {
//!     println!("progress {}/{} score {}", p.value.progress, p.value.length, p.value.score());
//! }
//! # Ok(())
//! # }
//! ```
//!
//! [iceoryx2]: https://docs.rs/iceoryx2

pub mod daemon;
mod error;
pub mod payload;

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant, SystemTime};

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::PortFactory as _;
use iceoryx2::prelude::SemanticString as _;
use iceoryx2::prelude::{
    BackpressureStrategy, NodeBuilder, NodeName, ServiceName, SignalHandlingMode, ZeroCopySend,
    ipc, ipc_threadsafe,
};
use iceoryx2::service::Service;

pub use error::IpcError;
pub use iceoryx2::config::Config;
pub use payload::{Event, Progress, flags};

/// The task name used when none is given.
pub const DEFAULT_TASK: &str = "default";
/// Longest task name accepted (service names must stay well below iceoryx2's limit).
pub const MAX_TASK_LEN: usize = 64;

/// A validated task name, the `<task>` of the service names.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Task(String);

impl Task {
    /// Validates `name`: 1 to [`MAX_TASK_LEN`] characters from `A-Z a-z 0-9 _ - .`, not
    /// starting with `.` or `-` (it also names files under the iceoryx2 root path).
    ///
    /// # Errors
    /// [`IpcError::InvalidTask`].
    pub fn new(name: &str) -> Result<Self, IpcError> {
        let ok = !name.is_empty()
            && name.len() <= MAX_TASK_LEN
            && !name.starts_with(['.', '-'])
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
        if ok {
            Ok(Self(name.to_owned()))
        } else {
            Err(IpcError::InvalidTask {
                task: name.to_owned(),
            })
        }
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// `tp2p/<task>/events`.
    pub fn events_service(&self) -> String {
        format!("tp2p/{}/{}", self.0, Event::SERVICE)
    }

    /// `tp2p/<task>/progress`.
    pub fn progress_service(&self) -> String {
        format!("tp2p/{}/{}", self.0, Progress::SERVICE)
    }
}

impl Default for Task {
    fn default() -> Self {
        Self(DEFAULT_TASK.to_owned())
    }
}

impl fmt::Display for Task {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Quality of service of one of the two services. Every process that opens a service must
/// ask for the same values (the Python module does): whoever creates the service fixes them,
/// and iceoryx2 refuses an opener that needs more.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Samples a subscriber buffers before the oldest is dropped.
    pub subscriber_buffer: usize,
    /// Samples a late-joining subscriber receives on connecting.
    pub history: usize,
    /// Publishers at most.
    pub max_publishers: usize,
    /// Subscribers at most.
    pub max_subscribers: usize,
    /// Nodes (processes) at most.
    pub max_nodes: usize,
}

/// A payload of one of the two services.
pub trait Payload: ZeroCopySend + Copy + fmt::Debug + 'static {
    /// The last part of the service name.
    const SERVICE: &'static str;
    /// The service's quality of service.
    const QOS: Qos;
}

impl Payload for Event {
    const SERVICE: &'static str = "events";
    /// The monitor buffers up to 1024 events; past that the oldest are lost (and reported).
    const QOS: Qos = Qos {
        subscriber_buffer: 1024,
        history: 0,
        max_publishers: 16,
        max_subscribers: 4,
        max_nodes: 32,
    };
}

impl Payload for Progress {
    const SERVICE: &'static str = "progress";
    /// History 1: the latest progress for late joiners.
    const QOS: Qos = Qos {
        subscriber_buffer: 256,
        history: 1,
        max_publishers: 2,
        max_subscribers: 16,
        max_nodes: 32,
    };
}

/// How long a [`Wait::Adaptive`] subscriber spins before it sleeps. A round trip through the
/// daemon takes about 4 µs when neither side sleeps; 10 µs covers that, and is short enough
/// not to keep the partner process off a busy core (a 50 µs spin was 6× slower than blocking
/// on a loaded 2-core machine). At most 10 µs of CPU per wait.
pub const ADAPTIVE_SPIN: Duration = Duration::from_micros(10);

/// The spin of a [`Wait::Adaptive`] subscriber, measured on its own waits: the full
/// [`ADAPTIVE_SPIN`] while answers come within it, halved after each wait that had to sleep
/// anyway (down to none), and the full spin again as a probe on every [`SpinBudget::PROBE`]th
/// such wait. A spin that keeps missing means the partner is not running (on a busy machine
/// it may be queued behind this very spin), so it is given up rather than paid on top of the
/// wake-up. Atomics (relaxed): a [`ThreadSafe`] subscriber is `Sync`.
#[derive(Debug)]
struct SpinBudget {
    nanos: AtomicU64,
    misses: AtomicU64,
}

impl SpinBudget {
    /// Every how many missed spins the full spin is tried again.
    const PROBE: u64 = 16;
    /// A spin shorter than this is no spin.
    const MIN_NANOS: u64 = 500;
    #[allow(clippy::cast_possible_truncation)] // 10 µs in ns fits u64
    const FULL: u64 = ADAPTIVE_SPIN.as_nanos() as u64;

    fn budget(&self) -> Duration {
        Duration::from_nanos(self.nanos.load(Ordering::Relaxed))
    }

    /// After a wait that got its sample: `slept` if the spin ran out first.
    fn record(&self, slept: bool) {
        // Count the misses only (a probe is every PROBE-th miss).
        let probe =
            slept && self.misses.fetch_add(1, Ordering::Relaxed) % Self::PROBE == Self::PROBE - 1;
        let next = if !slept || probe {
            Self::FULL
        } else {
            let half = self.nanos.load(Ordering::Relaxed) / 2;
            if half < Self::MIN_NANOS { 0 } else { half }
        };
        self.nanos.store(next, Ordering::Relaxed);
    }
}

impl Default for SpinBudget {
    fn default() -> Self {
        Self {
            nanos: AtomicU64::new(Self::FULL),
            misses: AtomicU64::new(0),
        }
    }
}

/// How a [`Subscriber`] waits for data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Wait {
    /// Spin on the queue for up to [`ADAPTIVE_SPIN`], then sleep on the event service: an
    /// answer that comes within the spin costs no kernel wake-up, and an idle subscriber uses
    /// no CPU. The spin shrinks (to none) while it keeps missing, and is probed again now and
    /// then, so that on a busy machine it costs no more than blocking.
    #[default]
    Adaptive,
    /// Sleep on the iceoryx2 event service until a publisher notifies (no CPU while idle;
    /// every sample pays a kernel wake-up).
    Blocking,
    /// Spin on the subscriber's queue: the lowest latency, one core at 100 % while waiting.
    BusyPoll,
}

/// Sets iceoryx2's log level from `IOX2_LOG_LEVEL`, else to errors only (at its default, info,
/// and even at warn it reports on every start which config file it loaded or that it used
/// none). Call it first thing in a binary.
pub fn init_logging() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}

/// Reads an iceoryx2 config file (TOML; in 0.10 the root directory key is `root-path`).
///
/// # Errors
/// [`IpcError::Config`] naming the file.
pub fn config_from_file(path: &std::path::Path) -> Result<Config, IpcError> {
    let err = |reason: String| IpcError::Config {
        path: path.to_owned(),
        reason,
    };
    let bytes = path.as_os_str().as_encoded_bytes();
    let file = iceoryx2::prelude::FilePath::new(bytes).map_err(|e| err(format!("{e:?}")))?;
    Config::from_file(&file).map_err(|e| err(format!("{e:?}")))
}

/// Nanoseconds since the Unix epoch, the default `stamp_ns` of [`Publisher::emit`].
pub fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// Ports for one thread: iceoryx2's `ipc` service, the default of [`Node`], [`Publisher`] and
/// [`Subscriber`].
pub type SingleThreaded = ipc::Service;

/// Ports that are `Send + Sync` (iceoryx2's `ipc_threadsafe` service: the same shared memory
/// behind a mutex), for a port used from a callback on another library's thread, such as a
/// Zenoh subscriber's. They talk to [`SingleThreaded`] ports of other processes as to their
/// own kind. Made by [`Node::thread_safe`].
pub type ThreadSafe = ipc_threadsafe::Service;

/// An iceoryx2 node: one per process, the factory of publishers and subscribers. `S` is the
/// port flavour, [`SingleThreaded`] unless made by [`Node::thread_safe`].
///
/// It installs no signal handlers (iceoryx2's own only reports SIGINT while it sleeps in
/// `Node::wait`); a daemon handles SIGINT/SIGTERM itself, as `tp2p monitor` does with `ctrlc`.
pub struct Node<S: Service = SingleThreaded> {
    node: iceoryx2::node::Node<S>,
}

impl<S: Service> fmt::Debug for Node<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Node")
            .field("name", &self.node.name().as_str())
            .finish_non_exhaustive()
    }
}

impl Node {
    /// A node with the global iceoryx2 config (`./config/iceoryx2.toml` first, see
    /// `docs/ipc.md`). `name` is informational (it shows in `iox2 node list`).
    ///
    /// # Errors
    /// [`IpcError::Node`].
    pub fn new(name: &str) -> Result<Self, IpcError> {
        Self::build(name, None)
    }

    /// A node with an explicit config, e.g. one with its own `root-path` and `prefix` so that
    /// tests running in parallel cannot see each other. Every process of a task must use the
    /// same config.
    ///
    /// # Errors
    /// [`IpcError::Node`].
    pub fn with_config(name: &str, config: &Config) -> Result<Self, IpcError> {
        Self::build(name, Some(config))
    }
}

impl Node<ThreadSafe> {
    /// A node whose ports are `Send + Sync` ([`ThreadSafe`]); `config` as in
    /// [`Node::with_config`], `None` for the global one.
    ///
    /// # Errors
    /// [`IpcError::Node`].
    pub fn thread_safe(name: &str, config: Option<&Config>) -> Result<Self, IpcError> {
        Self::build(name, config)
    }
}

impl<S: Service> Node<S> {
    fn build(name: &str, config: Option<&Config>) -> Result<Self, IpcError> {
        let mut builder = NodeBuilder::new().signal_handling_mode(SignalHandlingMode::Disabled);
        if let Ok(n) = NodeName::new(name) {
            builder = builder.name(&n);
        }
        if let Some(c) = config {
            builder = builder.config(c);
        }
        let node = builder.create::<S>().map_err(IpcError::Node)?;
        Ok(Self { node })
    }

    /// Removes the resources of dead processes of this config (e.g. a daemon killed with
    /// SIGKILL); iceoryx2 also does it whenever a node is created. Returns (cleaned, failed).
    pub fn cleanup_dead_nodes(&self) -> (u64, u64) {
        let r = self.node.try_cleanup_dead_nodes();
        (r.cleanups, r.failed_cleanups)
    }

    /// The config this node uses.
    pub fn config(&self) -> &Config {
        self.node.config()
    }

    /// A publisher of events to `tp2p/<task>/events`.
    ///
    /// # Errors
    /// Opening the services or creating the ports.
    pub fn event_publisher(&self, task: &Task) -> Result<Publisher<Event, S>, IpcError> {
        self.publisher(task)
    }

    /// The monitor's subscriber to `tp2p/<task>/events`.
    ///
    /// # Errors
    /// Opening the services or creating the ports.
    pub fn event_subscriber(
        &self,
        task: &Task,
        wait: Wait,
    ) -> Result<Subscriber<Event, S>, IpcError> {
        self.subscriber(task, wait)
    }

    /// The monitor's publisher of progress to `tp2p/<task>/progress`.
    ///
    /// # Errors
    /// Opening the services or creating the ports.
    pub fn progress_publisher(&self, task: &Task) -> Result<Publisher<Progress, S>, IpcError> {
        self.publisher(task)
    }

    /// A subscriber to `tp2p/<task>/progress`; it receives the latest progress on connecting.
    ///
    /// # Errors
    /// Opening the services or creating the ports.
    pub fn progress_subscriber(
        &self,
        task: &Task,
        wait: Wait,
    ) -> Result<Subscriber<Progress, S>, IpcError> {
        self.subscriber(task, wait)
    }

    /// A publisher of any [`Payload`] of `task`.
    ///
    /// # Errors
    /// Opening the services or creating the ports.
    pub fn publisher<T: Payload>(&self, task: &Task) -> Result<Publisher<T, S>, IpcError> {
        let (name, service, events) = self.open::<T>(task)?;
        let publisher = service
            .publisher_builder()
            // Never block on a slow or dead subscriber: its oldest samples are dropped.
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(|source| IpcError::Publisher {
                service: name.clone(),
                source,
            })?;
        let notifier = events
            .notifier_builder()
            .create()
            .map_err(|source| IpcError::Notifier {
                service: name.clone(),
                source,
            })?;
        Ok(Publisher {
            service: name,
            factory: service,
            port: publisher,
            notifier,
            notify: true,
            next_seq: 0,
        })
    }

    /// A subscriber to any [`Payload`] of `task`.
    ///
    /// # Errors
    /// Opening the services or creating the ports.
    pub fn subscriber<T: Payload>(
        &self,
        task: &Task,
        wait: Wait,
    ) -> Result<Subscriber<T, S>, IpcError> {
        let (name, service, events) = self.open::<T>(task)?;
        let port =
            service
                .subscriber_builder()
                .create()
                .map_err(|source| IpcError::Subscriber {
                    service: name.clone(),
                    source,
                })?;
        let listener = events
            .listener_builder()
            .create()
            .map_err(|source| IpcError::Listener {
                service: name.clone(),
                source,
            })?;
        Ok(Subscriber {
            service: name,
            port,
            listener,
            wait,
            spin: SpinBudget::default(),
        })
    }

    #[allow(clippy::type_complexity)]
    fn open<T: Payload>(
        &self,
        task: &Task,
    ) -> Result<
        (
            String,
            iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, T, ()>,
            iceoryx2::service::port_factory::event::PortFactory<S>,
        ),
        IpcError,
    > {
        let name = format!("tp2p/{}/{}", task.as_str(), T::SERVICE);
        // A valid task makes a valid service name; report it as the task's fault otherwise.
        let service_name = ServiceName::new(&name).map_err(|_| IpcError::InvalidTask {
            task: task.as_str().to_owned(),
        })?;
        let q = T::QOS;
        let service = self
            .node
            .service_builder(&service_name)
            .publish_subscribe::<T>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(q.subscriber_buffer)
            .history_size(q.history)
            .max_publishers(q.max_publishers)
            .max_subscribers(q.max_subscribers)
            .max_nodes(q.max_nodes)
            .open_or_create()
            .map_err(|source| IpcError::Service {
                service: name.clone(),
                source,
            })?;
        let events = self
            .node
            .service_builder(&service_name)
            .event()
            .open_or_create()
            .map_err(|source| IpcError::EventService {
                service: name.clone(),
                source,
            })?;
        Ok((name, service, events))
    }
}

/// Sends [`Payload`]s and wakes blocking subscribers. Never blocks.
pub struct Publisher<T: Payload, S: Service = SingleThreaded> {
    service: String,
    factory: iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, T, ()>,
    port: iceoryx2::port::publisher::Publisher<S, T, ()>,
    notifier: Notifier<S>,
    notify: bool,
    next_seq: u64,
}

impl<T: Payload, S: Service> fmt::Debug for Publisher<T, S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Publisher")
            .field("service", &self.service)
            .field("next_seq", &self.next_seq)
            .finish_non_exhaustive()
    }
}

impl<T: Payload, S: Service> Publisher<T, S> {
    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// This publisher's iceoryx2 id, as subscribers see it in [`Received::publisher`] (a
    /// bridge uses it to skip its own samples).
    pub fn id(&self) -> u128 {
        self.port.id().value()
    }

    /// Whether [`Publisher::send`] notifies the event service (default `true`). Turning it off
    /// saves a system call per sample when every subscriber busy-polls; blocking subscribers
    /// then only see data when their wait times out.
    pub fn set_notify(&mut self, notify: bool) {
        self.notify = notify;
    }

    /// Sends `value` as is and returns how many subscribers received it.
    ///
    /// # Errors
    /// [`IpcError::Send`], [`IpcError::Notify`].
    pub fn send(&self, value: T) -> Result<usize, IpcError> {
        let n = self
            .port
            .send_copy(value)
            .map_err(|source| IpcError::Send {
                service: self.service.clone(),
                source,
            })?;
        if self.notify {
            self.notifier.notify().map_err(|source| IpcError::Notify {
                service: self.service.clone(),
                source,
            })?;
        }
        Ok(n)
    }

    /// How many subscribers the service has now (for events: is a monitor running?).
    pub fn subscribers(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// Connects subscribers that appeared since the last send and hands them the history (the
    /// latest progress). Call it now and then while idle.
    ///
    /// # Errors
    /// [`IpcError::Send`] if a connection fails.
    pub fn update_connections(&self) -> Result<(), IpcError> {
        self.port.update_connections().map_err(|e| IpcError::Send {
            service: self.service.clone(),
            source: e.into(),
        })
    }

    /// The `seq` of the next [`Publisher::emit`] / [`Publisher::next_seq`].
    pub const fn peek_seq(&self) -> u64 {
        self.next_seq
    }

    /// Takes the next sequence number (0, 1, 2, ...).
    pub fn next_seq(&mut self) -> u64 {
        let s = self.next_seq;
        self.next_seq += 1;
        s
    }
}

impl<S: Service> Publisher<Event, S> {
    /// Sends vocabulary id `event` with the next `seq` and [`now_ns`] as its stamp.
    ///
    /// # Errors
    /// As [`Publisher::send`].
    pub fn emit(&mut self, event: u16) -> Result<Event, IpcError> {
        self.emit_stamped(event, now_ns())
    }

    /// Sends vocabulary id `event` with the next `seq` and the given stamp.
    ///
    /// # Errors
    /// As [`Publisher::send`].
    pub fn emit_stamped(&mut self, event: u16, stamp_ns: u64) -> Result<Event, IpcError> {
        let e = Event::new(self.next_seq, stamp_ns, event);
        self.send(e)?;
        self.next_seq += 1;
        Ok(e)
    }
}

/// A received sample and the publisher that sent it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received<T> {
    /// The payload.
    pub value: T,
    /// The sending publisher's iceoryx2 id (sequence numbers are per publisher).
    pub publisher: u128,
}

/// Receives [`Payload`]s, waiting as its [`Wait`] says.
pub struct Subscriber<T: Payload, S: Service = SingleThreaded> {
    service: String,
    port: iceoryx2::port::subscriber::Subscriber<S, T, ()>,
    listener: Listener<S>,
    wait: Wait,
    spin: SpinBudget,
}

impl<T: Payload, S: Service> fmt::Debug for Subscriber<T, S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Subscriber")
            .field("service", &self.service)
            .field("wait", &self.wait)
            .finish_non_exhaustive()
    }
}

impl<T: Payload, S: Service> Subscriber<T, S> {
    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// The next sample if one is queued; never waits.
    ///
    /// # Errors
    /// [`IpcError::Receive`].
    pub fn try_recv(&self) -> Result<Option<Received<T>>, IpcError> {
        let sample = self.port.receive().map_err(|source| IpcError::Receive {
            service: self.service.clone(),
            source,
        })?;
        Ok(sample.map(|s| Received {
            value: *s,
            publisher: s.header().publisher_id().value(),
        }))
    }

    /// The next sample, waiting up to `timeout` for one ([`Wait::Adaptive`]: spinning, then
    /// asleep; [`Wait::Blocking`]: asleep on the event service; [`Wait::BusyPoll`]: spinning).
    /// `None` on timeout. A signal may end the wait early.
    ///
    /// # Errors
    /// [`IpcError::Receive`], [`IpcError::Wait`].
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Option<Received<T>>, IpcError> {
        let start = Instant::now();
        let deadline = start + timeout;
        let spin_until = match self.wait {
            Wait::Adaptive => start + self.spin.budget().min(timeout),
            Wait::Blocking => start,
            Wait::BusyPoll => deadline,
        };
        let mut slept = false;
        loop {
            if let Some(r) = self.try_recv()? {
                if self.wait == Wait::Adaptive {
                    self.spin.record(slept);
                }
                return Ok(Some(r));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            if now < spin_until {
                core::hint::spin_loop();
            } else {
                slept = true;
                // Any wake-up (a notification, a stale one for data taken while spinning, a
                // signal) only means "look again"; the deadline alone ends the wait.
                match self.listener.timed_wait(|_| {}, deadline - now) {
                    Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                    Err(source) => {
                        return Err(IpcError::Wait {
                            service: self.service.clone(),
                            source,
                        });
                    }
                }
            }
        }
    }

    /// Drains the queue and returns the newest sample, waiting up to `timeout` if the queue is
    /// empty. For progress this is the latest-value view: a new subscriber's queue starts with
    /// the monitor's latest progress (the service's history), once the monitor has seen it.
    ///
    /// # Errors
    /// As [`Subscriber::recv_timeout`].
    pub fn latest(&self, timeout: Duration) -> Result<Option<Received<T>>, IpcError> {
        let mut last = self.recv_timeout(timeout)?;
        while let Some(r) = self.try_recv()? {
            last = Some(r);
        }
        Ok(last)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spin_budget_halves_on_misses_probes_and_recovers_on_a_hit() {
        let b = SpinBudget::default();
        let us = |b: &SpinBudget| b.budget().as_nanos();
        assert_eq!(us(&b), 10_000);
        let mut seen = Vec::new();
        for _ in 0..SpinBudget::PROBE {
            b.record(true);
            seen.push(us(&b));
        }
        // 10 µs halved: 5, 2.5, 1.25, 0.625 µs, then none (< 0.5 µs); the 16th miss probes.
        assert_eq!(&seen[..5], &[5_000, 2_500, 1_250, 625, 0]);
        assert!(seen[5..15].iter().all(|&n| n == 0), "{seen:?}");
        assert_eq!(seen[15], 10_000);
        b.record(true);
        assert_eq!(us(&b), 5_000);
        b.record(false);
        assert_eq!(us(&b), 10_000);
    }

    #[test]
    fn task_names_make_the_contract_service_names() {
        let t = Task::new("kitchen-2.a_b").unwrap();
        assert_eq!(t.events_service(), "tp2p/kitchen-2.a_b/events");
        assert_eq!(t.progress_service(), "tp2p/kitchen-2.a_b/progress");
        assert_eq!(Task::default().events_service(), "tp2p/default/events");
        for bad in [
            "",
            "a/b",
            ".hidden",
            "-x",
            "sp ace",
            "ü",
            &"x".repeat(MAX_TASK_LEN + 1),
        ] {
            assert!(
                matches!(Task::new(bad), Err(IpcError::InvalidTask { .. })),
                "{bad:?}"
            );
        }
    }
}
