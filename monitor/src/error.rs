//! Error types: one small `Copy` enum per operation, no payload that needs a heap.

use core::fmt;

macro_rules! error_impls {
    ($ty:ident { $($variant:pat => ($($arg:tt)+)),+ $(,)? }) => {
        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                match *self {
                    $($variant => write!(f, $($arg)+),)+
                }
            }
        }
        impl core::error::Error for $ty {}
    };
}

/// An invalid progress factor `p` or stationary factor `c` (Def. 4.3 needs `p > 1`, `0 < c < 1`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ParamError {
    /// The progress factor `p` is not a finite number greater than 1.
    Progress,
    /// The stationary factor `c` is not a finite number strictly between 0 and 1.
    Stationary,
}

error_impls!(ParamError {
    ParamError::Progress => ("progress factor p must be a finite number > 1"),
    ParamError::Stationary => ("stationary factor c must be a finite number with 0 < c < 1"),
});

/// Building an automaton from parts failed; nothing was built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum BuildError {
    /// `sigma_max` is empty: a task needs at least one event.
    EmptySequence,
    /// `sigma_max` is longer than the capacity `L` of the type.
    SequenceTooLong,
    /// The alphabet is empty.
    NoEvents,
    /// The alphabet is larger than the type's capacity (or reaches the reserved ε id).
    TooManyEvents,
    /// The automaton needs more states than the capacity `N` of the type.
    TooManyStates,
    /// An event id at this position of `sigma_max` is not below the alphabet size.
    EventOutOfRange {
        /// Position in `sigma_max`.
        position: u16,
    },
    /// `sigma_max` contains ε at this position; ε is never part of a word.
    EpsilonInSequence {
        /// Position in `sigma_max`.
        position: u16,
    },
    /// A state index is not below the number of states.
    StateOutOfRange,
    /// A weight is NaN or infinite.
    NonFiniteWeight,
    /// Invalid `p` or `c`.
    Param(ParamError),
}

error_impls!(BuildError {
    BuildError::EmptySequence => ("sigma_max is empty; a task needs at least one event"),
    BuildError::SequenceTooLong => ("sigma_max is longer than the monitor's capacity"),
    BuildError::NoEvents => ("the alphabet is empty"),
    BuildError::TooManyEvents => ("the alphabet is larger than the monitor's capacity"),
    BuildError::TooManyStates => ("the automaton has more states than the capacity"),
    BuildError::EventOutOfRange { position } => ("event at position {position} of sigma_max is not in the alphabet"),
    BuildError::EpsilonInSequence { position } => ("sigma_max contains the empty event at position {position}"),
    BuildError::StateOutOfRange => ("state index out of range"),
    BuildError::NonFiniteWeight => ("weight is not finite"),
    BuildError::Param(e) => ("{e}"),
});

impl From<ParamError> for BuildError {
    fn from(e: ParamError) -> Self {
        Self::Param(e)
    }
}

/// A step was refused; the monitor's state is unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum StepError {
    /// The event id is neither ε nor below the alphabet size.
    UnknownEvent,
    /// A state given to `set_state` is not reachable in this automaton.
    InvalidState,
}

error_impls!(StepError {
    StepError::UnknownEvent => ("event id is not in the alphabet"),
    StepError::InvalidState => ("state is out of range for this automaton"),
});

/// Reading a task file failed. Nothing is returned; the input is never trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum LoadError {
    /// The input ends before the task does.
    Truncated,
    /// The first four bytes are not `FORMAT_MAGIC` (`b"TP2P"`): not a task file.
    BadMagic,
    /// The format version is not one this build reads.
    UnsupportedVersion {
        /// The version found in the header.
        found: u16,
    },
    /// The automaton kind tag is unknown.
    UnsupportedKind {
        /// The tag found in the header.
        found: u8,
    },
    /// The bytes do not decode as the format describes (bad varint, bad UTF-8, bad length).
    Malformed,
    /// Bytes follow the end of the task.
    TrailingBytes,
    /// The vocabulary in the header is larger than this monitor's capacity `V`.
    TooManyEvents {
        /// Vocabulary size found in the header.
        found: u16,
    },
    /// `sigma_max` in the header is longer than this monitor's capacity `L`.
    SequenceTooLong {
        /// Sequence length found in the header.
        found: u16,
    },
    /// The header's counts disagree with the body.
    LengthMismatch,
    /// A vocabulary entry is the empty string.
    EmptyName {
        /// Event id of the entry.
        event: u16,
    },
    /// Two vocabulary entries have the same name.
    DuplicateName {
        /// Event id of the second entry.
        event: u16,
    },
    /// The body decodes but does not describe a valid task.
    Invalid(BuildError),
}

error_impls!(LoadError {
    LoadError::Truncated => ("task file is truncated"),
    LoadError::BadMagic => ("not a tp2p task file (bad magic; expected \"TP2P\")"),
    LoadError::UnsupportedVersion { found } => ("unsupported task file version {found} (this build reads version {})", crate::format::FORMAT_VERSION),
    LoadError::UnsupportedKind { found } => ("unsupported automaton kind {found}"),
    LoadError::Malformed => ("task file is malformed"),
    LoadError::TrailingBytes => ("unexpected bytes after the end of the task"),
    LoadError::TooManyEvents { found } => ("vocabulary of {found} events exceeds this monitor's capacity"),
    LoadError::SequenceTooLong { found } => ("sigma_max of length {found} exceeds this monitor's capacity"),
    LoadError::LengthMismatch => ("header counts disagree with the body"),
    LoadError::EmptyName { event } => ("event {event} has an empty name"),
    LoadError::DuplicateName { event } => ("event {event} repeats an earlier name"),
    LoadError::Invalid(e) => ("invalid task: {e}"),
});

impl From<BuildError> for LoadError {
    fn from(e: BuildError) -> Self {
        Self::Invalid(e)
    }
}

/// Writing a task file failed; the buffer's contents are unspecified.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum StoreError {
    /// The output buffer is too small.
    BufferFull,
    /// The task cannot be encoded (a count does not fit the header).
    Unencodable,
}

error_impls!(StoreError {
    StoreError::BufferFull => ("output buffer is too small for the task file"),
    StoreError::Unencodable => ("task cannot be encoded"),
});

/// Invalid reward-shaping parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ShapeError {
    /// `r_p` or `r_c` is negative or not finite.
    Bonus,
    /// The discount `gamma` is not in `(0, 1]`.
    Gamma,
    /// The potential scale is not finite.
    Scale,
}

error_impls!(ShapeError {
    ShapeError::Bonus => ("r_p and r_c must be finite and >= 0"),
    ShapeError::Gamma => ("gamma must be in (0, 1]"),
    ShapeError::Scale => ("potential scale must be finite"),
});

/// Every monitor error is the input's fault (a task file, a parameter, an event id), except a
/// task that cannot be written: the output buffer is the caller's.
mod fault {
    use tp2p_fault::{Classify, Fault};

    impl Classify for super::ParamError {
        fn fault(&self) -> Fault {
            Fault::Input
        }
    }
    impl Classify for super::BuildError {
        fn fault(&self) -> Fault {
            Fault::Input
        }
    }
    impl Classify for super::StepError {
        fn fault(&self) -> Fault {
            Fault::Input
        }
    }
    impl Classify for super::LoadError {
        fn fault(&self) -> Fault {
            Fault::Input
        }
    }
    impl Classify for super::ShapeError {
        fn fault(&self) -> Fault {
            Fault::Input
        }
    }
    impl Classify for super::StoreError {
        fn fault(&self) -> Fault {
            Fault::Run
        }
    }
    impl Classify for crate::UnknownRuleName {
        fn fault(&self) -> Fault {
            Fault::Input
        }
    }
}
