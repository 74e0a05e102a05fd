//! A task's Zenoh side, the one definition that `tp2p bridge` ([`crate::run`]) and a monitor
//! serving Zenoh itself (`tp2p monitor --zenoh-listen`) share: a session on the project's
//! configuration ([`crate::zenoh_config`]: explicit endpoints, scouting off, low-latency
//! transport), reliable publishers of the task's progress and events that block rather than
//! drop, and the events other sessions publish, handed to a callback inside Zenoh's receive
//! path (no thread of ours in between). Payloads are docs/ipc.md's `repr(C)` bytes.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use tp2p_ipc::{Event, Progress, Task};
use zenoh::Wait as _;
use zenoh::qos::CongestionControl;
use zenoh::sample::Locality;

use crate::{BridgeError, EndPoint, events_key, progress_key, zenoh_config, zerr};

/// An open Zenoh session of one task, with its two publishers. `Send + Sync`: publish from
/// any thread, including Zenoh's own callbacks.
pub struct Link {
    session: zenoh::Session,
    progress: zenoh::pubsub::Publisher<'static>,
    events: zenoh::pubsub::Publisher<'static>,
    task: Task,
}

impl std::fmt::Debug for Link {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Link")
            .field("task", &self.task)
            .finish_non_exhaustive()
    }
}

impl Link {
    /// Opens the session (listening on `listen`, connecting to `connect`; a connect endpoint
    /// that is not up yet is retried in the background) and declares the publishers.
    ///
    /// # Errors
    /// [`BridgeError::NoEndpoint`], [`BridgeError::Config`], [`BridgeError::Zenoh`] (e.g. a
    /// listen address not on this host, or a port in use).
    pub fn open(
        task: &Task,
        listen: &[EndPoint],
        connect: &[EndPoint],
    ) -> Result<Self, BridgeError> {
        let session = zenoh::open(zenoh_config(listen, connect)?)
            .wait()
            .map_err(zerr("open the Zenoh session"))?;
        let progress = publisher(&session, progress_key(task))?;
        let events = publisher(&session, events_key(task))?;
        Ok(Self {
            session,
            progress,
            events,
            task: task.clone(),
        })
    }

    /// Publishes `p` on `tp2p/<task>/progress`.
    ///
    /// # Errors
    /// [`BridgeError::Zenoh`].
    pub fn publish_progress(&self, p: &Progress) -> Result<(), BridgeError> {
        put(&self.progress, p.to_bytes().to_vec())
    }

    /// Publishes `e` on `tp2p/<task>/events`.
    ///
    /// # Errors
    /// [`BridgeError::Zenoh`].
    pub fn publish_event(&self, e: &Event) -> Result<(), BridgeError> {
        put(&self.events, e.to_bytes().to_vec())
    }

    /// Calls `on_event` for every event that another Zenoh session publishes on
    /// `tp2p/<task>/events`, inside Zenoh's receive callback (keep it short: Zenoh's receive
    /// path waits for it). Samples that are not 24 bytes are counted, not passed on.
    ///
    /// # Errors
    /// [`BridgeError::Zenoh`].
    pub fn on_events(
        &self,
        on_event: impl Fn(Event) + Send + Sync + 'static,
    ) -> Result<EventsIn, BridgeError> {
        let malformed = Arc::new(AtomicU64::new(0));
        let bad = Arc::clone(&malformed);
        let key = events_key(&self.task);
        let sub = self
            .session
            .declare_subscriber(key.clone())
            .allowed_origin(Locality::Remote)
            .callback(
                move |sample| match Event::from_bytes(&sample.payload().to_bytes()) {
                    Some(e) => on_event(e),
                    None => {
                        bad.fetch_add(1, Ordering::Relaxed);
                    }
                },
            )
            .wait()
            .map_err(zerr(format!("subscribe to Zenoh key {key}")))?;
        Ok(EventsIn { sub, malformed })
    }

    /// Closes the session (after the last publication has been written out).
    ///
    /// # Errors
    /// [`BridgeError::Zenoh`].
    pub fn close(self) -> Result<(), BridgeError> {
        let Self {
            session,
            progress,
            events,
            ..
        } = self;
        drop((progress, events));
        session
            .close()
            .wait()
            .map_err(zerr("close the Zenoh session"))
    }
}

/// The subscription of [`Link::on_events`]; the callback runs until [`EventsIn::close`].
pub struct EventsIn {
    sub: zenoh::pubsub::Subscriber<()>,
    malformed: Arc<AtomicU64>,
}

impl std::fmt::Debug for EventsIn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EventsIn")
            .field("malformed", &self.malformed())
            .finish_non_exhaustive()
    }
}

impl EventsIn {
    /// Samples on the events key that were not an event (not 24 bytes), so far.
    pub fn malformed(&self) -> u64 {
        self.malformed.load(Ordering::Relaxed)
    }

    /// Stops the callback (no call after this returns); the malformed count.
    ///
    /// # Errors
    /// [`BridgeError::Zenoh`].
    pub fn close(self) -> Result<u64, BridgeError> {
        let n = self.malformed();
        self.sub
            .undeclare()
            .wait()
            .map_err(zerr("undeclare the Zenoh events subscriber"))?;
        Ok(n)
    }
}

fn put(publisher: &zenoh::pubsub::Publisher<'static>, bytes: Vec<u8>) -> Result<(), BridgeError> {
    publisher.put(bytes).wait().map_err(zerr(format!(
        "publish on Zenoh key {}",
        publisher.key_expr()
    )))
}

/// A reliable publisher that blocks rather than drops when the network is slow, heard by
/// other sessions only.
fn publisher(
    session: &zenoh::Session,
    key: String,
) -> Result<zenoh::pubsub::Publisher<'static>, BridgeError> {
    let what = format!("declare a publisher on Zenoh key {key}");
    session
        .declare_publisher(key)
        .congestion_control(CongestionControl::Block)
        .allowed_destination(Locality::Remote)
        .wait()
        .map_err(zerr(what))
}
