//! [`IpcError`]: every failure of the crate, each naming the service it happened on and
//! carrying iceoryx2's own error as its source.

use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::listener::{ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::{ReceiveError, SendError};
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;

/// Errors of `tp2p-ipc`. Messages are lower-case fragments meant to be printed as a chain.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IpcError {
    /// The task name cannot be part of a service name.
    #[error(
        "invalid task name {task:?}: use 1 to {max} characters from A-Z a-z 0-9 _ - . (not starting with . or -)",
        max = crate::MAX_TASK_LEN
    )]
    InvalidTask {
        /// The name given.
        task: String,
    },
    /// An iceoryx2 config file could not be used.
    #[error("cannot use the iceoryx2 config {}: {reason}", path.display())]
    Config {
        /// The file.
        path: std::path::PathBuf,
        /// What iceoryx2 said.
        reason: String,
    },
    /// The iceoryx2 node could not be created (bad config, no shared memory, ...).
    #[error("cannot create the iceoryx2 node")]
    Node(#[source] NodeCreationFailure),
    /// A publish-subscribe service could not be opened or created; a mismatch in payload type
    /// or quality of service with an existing service shows up here.
    #[error("cannot open or create service {service}")]
    Service {
        /// The service name.
        service: String,
        /// The cause.
        #[source]
        source: PublishSubscribeOpenOrCreateError,
    },
    /// The wake-up (event) service could not be opened or created.
    #[error("cannot open or create the event service {service}")]
    EventService {
        /// The service name.
        service: String,
        /// The cause.
        #[source]
        source: EventOpenOrCreateError,
    },
    /// No publisher port (e.g. the service's publisher limit is reached).
    #[error("cannot create a publisher on {service}")]
    Publisher {
        /// The service name.
        service: String,
        /// The cause.
        #[source]
        source: PublisherCreateError,
    },
    /// No subscriber port.
    #[error("cannot create a subscriber on {service}")]
    Subscriber {
        /// The service name.
        service: String,
        /// The cause.
        #[source]
        source: SubscriberCreateError,
    },
    /// No notifier port on the wake-up service.
    #[error("cannot create a notifier on {service}")]
    Notifier {
        /// The service name.
        service: String,
        /// The cause.
        #[source]
        source: NotifierCreateError,
    },
    /// No listener port on the wake-up service.
    #[error("cannot create a listener on {service}")]
    Listener {
        /// The service name.
        service: String,
        /// The cause.
        #[source]
        source: ListenerCreateError,
    },
    /// Sending a sample failed.
    #[error("cannot send on {service}")]
    Send {
        /// The service name.
        service: String,
        /// The cause.
        #[source]
        source: SendError,
    },
    /// Receiving a sample failed.
    #[error("cannot receive on {service}")]
    Receive {
        /// The service name.
        service: String,
        /// The cause.
        #[source]
        source: ReceiveError,
    },
    /// Waking the subscribers failed.
    #[error("cannot notify on {service}")]
    Notify {
        /// The service name.
        service: String,
        /// The cause.
        #[source]
        source: NotifierNotifyError,
    },
    /// Waiting for a wake-up failed.
    #[error("cannot wait on {service}")]
    Wait {
        /// The service name.
        service: String,
        /// The cause.
        #[source]
        source: ListenerWaitError,
    },
}

/// An invalid task name is the input's; iceoryx2's failures are the run's.
impl tp2p_fault::Classify for IpcError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::input_if(matches!(self, Self::InvalidTask { .. }))
    }
}
