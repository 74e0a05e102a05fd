//! # tp2p-ipc
//!
//! Zero-copy services that carry events to a monitor and progress back out, between processes.
//! The iceoryx2 transport is tracked in its own issue; this crate fixes the service names the
//! rest of the workspace builds against.

/// Service names, in one place.
pub mod service {
    /// Robots and labellers publish [`tp2p_monitor::Event`]s here.
    pub const EVENTS: &str = "tp2p/monitor/events";
    /// The monitor daemon publishes progress and reward here.
    pub const PROGRESS: &str = "tp2p/monitor/progress";
}
