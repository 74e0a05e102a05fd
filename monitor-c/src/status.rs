//! `tp2p_status`: the result of every fallible call, one value per monitor error.

use core::ffi::c_char;

use ::tp2p_monitor::{BuildError, LoadError, ParamError, ShapeError, StepError};

/// The result of a call: `TP2P_OK` (0) or the reason it failed. A failed call changes nothing
/// the caller can see, except that a failed `tp2p_task_load` leaves the task unloaded.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(non_camel_case_types, reason = "C names")]
pub enum tp2p_status {
    /// Success.
    TP2P_OK = 0,
    /// A pointer argument was NULL.
    TP2P_ERR_NULL = 1,
    /// The task or shaper was not set up by `tp2p_task_load` / `tp2p_shaper_*`, or its last
    /// `tp2p_task_load` failed.
    TP2P_ERR_NOT_LOADED = 2,
    /// The task file ends before the task does.
    TP2P_ERR_TRUNCATED = 3,
    /// The first four bytes are not "TP2P": not a task file.
    TP2P_ERR_BAD_MAGIC = 4,
    /// The task file's format version is not one this library reads.
    TP2P_ERR_UNSUPPORTED_VERSION = 5,
    /// The task file holds an automaton kind this library does not know.
    TP2P_ERR_UNSUPPORTED_KIND = 6,
    /// The bytes do not decode as the format describes (bad varint, bad UTF-8, bad length).
    TP2P_ERR_MALFORMED = 7,
    /// Bytes follow the end of the task.
    TP2P_ERR_TRAILING_BYTES = 8,
    /// The vocabulary is larger than `TP2P_MAX_EVENTS`.
    TP2P_ERR_TOO_MANY_EVENTS = 9,
    /// `sigma_max` is longer than `TP2P_MAX_SEQUENCE`.
    TP2P_ERR_SEQUENCE_TOO_LONG = 10,
    /// The task file's header counts disagree with its body.
    TP2P_ERR_LENGTH_MISMATCH = 11,
    /// A vocabulary entry is the empty string.
    TP2P_ERR_EMPTY_NAME = 12,
    /// Two vocabulary entries have the same name.
    TP2P_ERR_DUPLICATE_NAME = 13,
    /// The progress factor p (> 1) or the stationary factor c (0 < c < 1) is invalid.
    TP2P_ERR_BAD_PARAMS = 14,
    /// The task file decodes but does not describe a valid task (for example an id of
    /// `sigma_max` outside the vocabulary).
    TP2P_ERR_INVALID_TASK = 15,
    /// The event id is neither `TP2P_EPSILON` nor in the task's vocabulary.
    TP2P_ERR_UNKNOWN_EVENT = 16,
    /// No event of the task has this name.
    TP2P_ERR_UNKNOWN_NAME = 17,
    /// r_p or r_c is negative or not finite.
    TP2P_ERR_BAD_BONUS = 18,
    /// gamma is not in (0, 1].
    TP2P_ERR_BAD_GAMMA = 19,
    /// The potential scale is not finite.
    TP2P_ERR_BAD_SCALE = 20,
}

use tp2p_status as S;

/// Every status, in order (`ALL[i]` has the value `i`).
pub(crate) const ALL: [tp2p_status; 21] = [
    S::TP2P_OK,
    S::TP2P_ERR_NULL,
    S::TP2P_ERR_NOT_LOADED,
    S::TP2P_ERR_TRUNCATED,
    S::TP2P_ERR_BAD_MAGIC,
    S::TP2P_ERR_UNSUPPORTED_VERSION,
    S::TP2P_ERR_UNSUPPORTED_KIND,
    S::TP2P_ERR_MALFORMED,
    S::TP2P_ERR_TRAILING_BYTES,
    S::TP2P_ERR_TOO_MANY_EVENTS,
    S::TP2P_ERR_SEQUENCE_TOO_LONG,
    S::TP2P_ERR_LENGTH_MISMATCH,
    S::TP2P_ERR_EMPTY_NAME,
    S::TP2P_ERR_DUPLICATE_NAME,
    S::TP2P_ERR_BAD_PARAMS,
    S::TP2P_ERR_INVALID_TASK,
    S::TP2P_ERR_UNKNOWN_EVENT,
    S::TP2P_ERR_UNKNOWN_NAME,
    S::TP2P_ERR_BAD_BONUS,
    S::TP2P_ERR_BAD_GAMMA,
    S::TP2P_ERR_BAD_SCALE,
];

impl tp2p_status {
    /// Its one-line description, as `tp2p_status_str` returns it.
    pub(crate) const fn message(self) -> &'static core::ffi::CStr {
        match self {
            Self::TP2P_OK => c"ok",
            Self::TP2P_ERR_NULL => c"a pointer argument is NULL",
            Self::TP2P_ERR_NOT_LOADED => {
                c"the task or shaper was not set up (or its last load failed)"
            }
            Self::TP2P_ERR_TRUNCATED => c"task file is truncated",
            Self::TP2P_ERR_BAD_MAGIC => c"not a tp2p task file (bad magic; expected \"TP2P\")",
            Self::TP2P_ERR_UNSUPPORTED_VERSION => c"unsupported task file version",
            Self::TP2P_ERR_UNSUPPORTED_KIND => c"unsupported automaton kind",
            Self::TP2P_ERR_MALFORMED => c"task file is malformed",
            Self::TP2P_ERR_TRAILING_BYTES => c"unexpected bytes after the end of the task",
            Self::TP2P_ERR_TOO_MANY_EVENTS => c"vocabulary exceeds this library's capacity",
            Self::TP2P_ERR_SEQUENCE_TOO_LONG => c"sigma_max exceeds this library's capacity",
            Self::TP2P_ERR_LENGTH_MISMATCH => c"header counts disagree with the body",
            Self::TP2P_ERR_EMPTY_NAME => c"an event has an empty name",
            Self::TP2P_ERR_DUPLICATE_NAME => c"an event repeats an earlier name",
            Self::TP2P_ERR_BAD_PARAMS => {
                c"progress factor p must be > 1 and stationary factor c in (0, 1)"
            }
            Self::TP2P_ERR_INVALID_TASK => c"invalid task",
            Self::TP2P_ERR_UNKNOWN_EVENT => c"event id is not in the alphabet",
            Self::TP2P_ERR_UNKNOWN_NAME => c"no event of the task has this name",
            Self::TP2P_ERR_BAD_BONUS => c"r_p and r_c must be finite and >= 0",
            Self::TP2P_ERR_BAD_GAMMA => c"gamma must be in (0, 1]",
            Self::TP2P_ERR_BAD_SCALE => c"potential scale must be finite",
        }
    }
}

impl From<LoadError> for tp2p_status {
    fn from(e: LoadError) -> Self {
        match e {
            LoadError::Truncated => Self::TP2P_ERR_TRUNCATED,
            LoadError::BadMagic => Self::TP2P_ERR_BAD_MAGIC,
            LoadError::UnsupportedVersion { .. } => Self::TP2P_ERR_UNSUPPORTED_VERSION,
            LoadError::UnsupportedKind { .. } => Self::TP2P_ERR_UNSUPPORTED_KIND,
            LoadError::Malformed => Self::TP2P_ERR_MALFORMED,
            LoadError::TrailingBytes => Self::TP2P_ERR_TRAILING_BYTES,
            LoadError::TooManyEvents { .. } => Self::TP2P_ERR_TOO_MANY_EVENTS,
            LoadError::SequenceTooLong { .. } => Self::TP2P_ERR_SEQUENCE_TOO_LONG,
            LoadError::LengthMismatch => Self::TP2P_ERR_LENGTH_MISMATCH,
            LoadError::EmptyName { .. } => Self::TP2P_ERR_EMPTY_NAME,
            LoadError::DuplicateName { .. } => Self::TP2P_ERR_DUPLICATE_NAME,
            LoadError::Invalid(BuildError::Param(_)) => Self::TP2P_ERR_BAD_PARAMS,
            // Any other build error, and load errors added later.
            _ => Self::TP2P_ERR_INVALID_TASK,
        }
    }
}

impl From<StepError> for tp2p_status {
    fn from(_: StepError) -> Self {
        // `Monitor::step` refuses only unknown ids (`InvalidState` comes from `set_state`).
        Self::TP2P_ERR_UNKNOWN_EVENT
    }
}

impl From<ShapeError> for tp2p_status {
    fn from(e: ShapeError) -> Self {
        match e {
            ShapeError::Bonus => Self::TP2P_ERR_BAD_BONUS,
            ShapeError::Gamma => Self::TP2P_ERR_BAD_GAMMA,
            _ => Self::TP2P_ERR_BAD_SCALE,
        }
    }
}

impl From<ParamError> for tp2p_status {
    fn from(_: ParamError) -> Self {
        Self::TP2P_ERR_BAD_PARAMS
    }
}

/// A status as its raw value, as C passes it: any `int`, not only the values of the enum.
#[repr(transparent)]
#[derive(Debug, Clone, Copy)]
pub struct StatusCode(core::ffi::c_int);

/// A static, NUL-terminated, one-line English description of `status`; never NULL (a value that
/// is not a `tp2p_status` gives "unknown status").
#[unsafe(no_mangle)]
pub extern "C" fn tp2p_status_str(status: StatusCode) -> *const c_char {
    let text = usize::try_from(status.0)
        .ok()
        .and_then(|i| ALL.get(i))
        .map_or(c"unknown status", |s| s.message());
    text.as_ptr()
}

/// `status`, through a cold call: a hot function's error returns (`tp2p_monitor_step`'s NULL and
/// unknown-event ones) become tail calls off its straight line, which then returns `TP2P_OK`
/// with one move instead of merging three statuses into one register (2 instructions per event
/// on Cortex-M). `extern "C"`: returns the C enum as it is, so the tail call needs no
/// conversion. `black_box`: else LLVM folds the constant back into the caller.
#[cold]
#[inline(never)]
pub(crate) extern "C" fn cold(status: tp2p_status) -> tp2p_status {
    core::hint::black_box(status)
}
