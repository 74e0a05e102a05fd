//! Task files: `tp2p_task_load` and the vocabulary (names ↔ event ids).

use ::tp2p_monitor::{Event, TaskFile, UnknownEvent};

use crate::storage::{self, tp2p_task};
use crate::{UnknownEventCode, tp2p_status};

/// Loads and checks a task file (the output of `tp2p compile`, format in docs/format.md) into
/// `task`. No allocation: the names stay in `bytes`, which must stay valid and unchanged while
/// `task` (not the monitors made from it) is used. On failure the task is left unloaded and every
/// other call on it returns `TP2P_ERR_NOT_LOADED` (or 0). Never reads outside `bytes[0..len)`,
/// whatever they contain.
///
/// Returns `TP2P_OK`, `TP2P_ERR_NULL`, or the first problem found in the file, checked in this
/// order: `TP2P_ERR_TRUNCATED`, `TP2P_ERR_BAD_MAGIC`, `TP2P_ERR_UNSUPPORTED_VERSION`,
/// `TP2P_ERR_UNSUPPORTED_KIND`, `TP2P_ERR_TOO_MANY_EVENTS`, `TP2P_ERR_SEQUENCE_TOO_LONG`,
/// `TP2P_ERR_MALFORMED`, `TP2P_ERR_LENGTH_MISMATCH`, `TP2P_ERR_TRAILING_BYTES`,
/// `TP2P_ERR_BAD_PARAMS`, `TP2P_ERR_INVALID_TASK`, `TP2P_ERR_EMPTY_NAME`,
/// `TP2P_ERR_DUPLICATE_NAME`.
///
/// # Safety
/// `task` is NULL or points to writable `tp2p_task` storage; `bytes` is NULL or points to `len`
/// readable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_task_load(
    task: *mut tp2p_task,
    bytes: *const u8,
    len: usize,
) -> tp2p_status {
    if task.is_null() {
        return tp2p_status::TP2P_ERR_NULL;
    }
    if bytes.is_null() || isize::try_from(len).is_err() {
        // SAFETY: `task` is non-NULL and writable (the caller's contract).
        unsafe { storage::set_task(task, None) };
        return tp2p_status::TP2P_ERR_NULL;
    }
    // SAFETY: `bytes` points to `len <= isize::MAX` readable bytes, which the caller keeps
    // valid and unchanged while the task is used (the `'static` stands for that promise).
    let bytes: &'static [u8] = unsafe { core::slice::from_raw_parts(bytes, len) };
    let (loaded, status) = match TaskFile::load(bytes) {
        Ok(t) => (Some(t), tp2p_status::TP2P_OK),
        Err(e) => (None, e.into()),
    };
    // SAFETY: `task` is non-NULL and writable.
    unsafe { storage::set_task(task, loaded) };
    status
}

/// Looks up the event called `name` (`name_len` bytes, no NUL needed; case-sensitive) and
/// writes its id to `*event`. Returns `TP2P_OK`, `TP2P_ERR_NULL`, `TP2P_ERR_NOT_LOADED`, or
/// `TP2P_ERR_UNKNOWN_NAME` (then `*event` is unchanged).
///
/// # Safety
/// `task` is NULL or a `tp2p_task`; `name` is NULL or points to `name_len` readable bytes;
/// `event` is NULL or points to a writable `uint16_t`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_task_event(
    task: *const tp2p_task,
    name: *const core::ffi::c_char,
    name_len: usize,
    event: *mut u16,
) -> tp2p_status {
    // SAFETY: the caller's contract for `task`.
    let task = match unsafe { storage::task(task) } {
        Ok(t) => t,
        Err(status) => return status,
    };
    if name.is_null() || event.is_null() || isize::try_from(name_len).is_err() {
        return tp2p_status::TP2P_ERR_NULL;
    }
    // SAFETY: `name` points to `name_len <= isize::MAX` readable bytes (the caller's contract).
    let bytes = unsafe { core::slice::from_raw_parts(name.cast::<u8>(), name_len) };
    // Names in a task are UTF-8, so other bytes name no event.
    let Some(found) = core::str::from_utf8(bytes).ok().and_then(|n| task.event(n)) else {
        return tp2p_status::TP2P_ERR_UNKNOWN_NAME;
    };
    // SAFETY: `event` is non-NULL and writable.
    unsafe { event.write(found.id()) };
    tp2p_status::TP2P_OK
}

/// The event `name` stands for under `rule`, the project's one rule for names outside the task's
/// vocabulary: its id if the task has the name, else `TP2P_OTHER` (`TP2P_UNKNOWN_OFF_TASK`),
/// `TP2P_EPSILON` (`TP2P_UNKNOWN_IGNORE`), or `TP2P_ERR_UNKNOWN_NAME` (`TP2P_UNKNOWN_ERROR`, or a
/// `rule` that is not a `tp2p_unknown_event`; then `*event` is unchanged). Also returns
/// `TP2P_ERR_NULL` and `TP2P_ERR_NOT_LOADED` as `tp2p_task_event` does.
///
/// # Safety
/// As `tp2p_task_event`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_task_resolve(
    task: *const tp2p_task,
    name: *const core::ffi::c_char,
    name_len: usize,
    rule: UnknownEventCode,
    event: *mut u16,
) -> tp2p_status {
    let mut found = Event::EPSILON.id();
    // SAFETY: the caller's contract for `task` and `name`; `found` is a valid `uint16_t`.
    let known = match unsafe { tp2p_task_event(task, name, name_len, &raw mut found) } {
        tp2p_status::TP2P_OK => Some(Event::new(found)),
        tp2p_status::TP2P_ERR_UNKNOWN_NAME => None,
        status => return status,
    };
    if event.is_null() {
        return tp2p_status::TP2P_ERR_NULL;
    }
    let Some(e) = rule.rule().and_then(|r| r.resolve(known)) else {
        return tp2p_status::TP2P_ERR_UNKNOWN_NAME;
    };
    // SAFETY: `event` is non-NULL and writable (the caller's contract).
    unsafe { event.write(e.id()) };
    tp2p_status::TP2P_OK
}

impl UnknownEventCode {
    /// The rule this code stands for, or `None` for a value C made up.
    const fn rule(self) -> Option<UnknownEvent> {
        match self.0 {
            0 => Some(UnknownEvent::OffTask),
            1 => Some(UnknownEvent::Ignore),
            2 => Some(UnknownEvent::Error),
            _ => None,
        }
    }
}

/// The name of event `event`: writes a pointer into the task file's bytes to `*name` and its
/// length to `*name_len` (not NUL-terminated: print with `"%.*s"`). Returns `TP2P_OK`,
/// `TP2P_ERR_NULL`, `TP2P_ERR_NOT_LOADED`, or `TP2P_ERR_UNKNOWN_EVENT` for `TP2P_EPSILON` and ids
/// outside the vocabulary.
///
/// # Safety
/// `task` is NULL or a `tp2p_task`; `name` and `name_len` are NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_task_name(
    task: *const tp2p_task,
    event: u16,
    name: *mut *const core::ffi::c_char,
    name_len: *mut usize,
) -> tp2p_status {
    // SAFETY: the caller's contract for `task`.
    let task = match unsafe { storage::task(task) } {
        Ok(t) => t,
        Err(status) => return status,
    };
    if name.is_null() || name_len.is_null() {
        return tp2p_status::TP2P_ERR_NULL;
    }
    let Some(found) = task.name(Event::new(event)) else {
        return tp2p_status::TP2P_ERR_UNKNOWN_EVENT;
    };
    // SAFETY: non-NULL and writable (the caller's contract).
    unsafe { name.write(found.as_ptr().cast()) };
    // SAFETY: as `name`.
    unsafe { name_len.write(found.len()) };
    tp2p_status::TP2P_OK
}

/// `n`, the number of events in `sigma_max`; 0 for NULL or a task that is not loaded.
///
/// # Safety
/// `task` is NULL or a `tp2p_task`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_task_len(task: *const tp2p_task) -> u16 {
    // SAFETY: the caller's contract.
    unsafe { storage::task(task) }.map_or(0, |t| t.wfa().len())
}

/// The vocabulary size (event ids are `0 .. tp2p_task_n_events(task) - 1`); 0 for NULL or a task
/// that is not loaded.
///
/// # Safety
/// `task` is NULL or a `tp2p_task`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_task_n_events(task: *const tp2p_task) -> u16 {
    // SAFETY: the caller's contract.
    unsafe { storage::task(task) }.map_or(0, |t| t.wfa().n_events())
}
