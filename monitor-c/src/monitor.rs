//! The compiled accepting monitor (Def. 4.3): `tp2p_monitor_init`, `tp2p_monitor_step` and the
//! score. The step is `Mon::step`; this file only moves its result into C types.

use ::tp2p_monitor::{Event, Step, StepKind};

use crate::storage::{self, Mon, tp2p_monitor, tp2p_task};
use crate::{StepKindCode, status, tp2p_status, tp2p_step};

/// Sets `monitor` to the start of `task`'s `sigma_max` (progress 0, no deviation). The monitor
/// copies the automaton: `task` and its bytes may be reused or freed afterwards. Returns
/// `TP2P_OK`, `TP2P_ERR_NULL` or `TP2P_ERR_NOT_LOADED` (then `monitor` is unchanged).
///
/// # Safety
/// `monitor` is NULL or points to writable `tp2p_monitor` storage; `task` is NULL or a
/// `tp2p_task`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_monitor_init(
    monitor: *mut tp2p_monitor,
    task: *const tp2p_task,
) -> tp2p_status {
    if monitor.is_null() {
        return tp2p_status::TP2P_ERR_NULL;
    }
    // SAFETY: the caller's contract for `task`.
    match unsafe { storage::task(task) } {
        Ok(task) => {
            // SAFETY: `monitor` is non-NULL and writable.
            unsafe { storage::set_monitor(monitor, task.monitor()) };
            tp2p_status::TP2P_OK
        }
        Err(status) => status,
    }
}

/// Reads one event: its id in the task's vocabulary, or `TP2P_EPSILON` (nothing happened). O(1),
/// no allocation, no call but on an error return. Writes what it did to `*step` and returns
/// `TP2P_OK`; returns `TP2P_ERR_UNKNOWN_EVENT` for any other id and `TP2P_ERR_NULL` for a NULL
/// argument, and then changes neither the monitor nor `*step`.
///
/// # Safety
/// `monitor` is NULL or a `tp2p_monitor` set up by `tp2p_monitor_init`; `step` is NULL or
/// writable; neither is used by another thread during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_monitor_step(
    monitor: *mut tp2p_monitor,
    event: u16,
    step: *mut tp2p_step,
) -> tp2p_status {
    // SAFETY: the caller's contract.
    let (Some(m), false) = (unsafe { storage::monitor_mut(monitor) }, step.is_null()) else {
        return status::cold(tp2p_status::TP2P_ERR_NULL);
    };
    // `step_with`: each outcome writes `*step` itself (one register copy fewer per event).
    // SAFETY: `step` is non-NULL and writable; `put` runs only on success.
    let put = |s: Step| unsafe { step.write(s.into()) };
    match m.step_with(Event::new(event), put) {
        Ok(()) => tp2p_status::TP2P_OK,
        Err(e) => status::cold(e.into()),
    }
}

impl From<Step> for tp2p_step {
    #[inline]
    fn from(s: Step) -> Self {
        Self {
            kind: StepKindCode::from(s.kind),
            from: s.from,
            to: s.to,
        }
    }
}

impl From<StepKind> for StepKindCode {
    #[inline]
    fn from(kind: StepKind) -> Self {
        Self(match kind {
            StepKind::Advanced => 0,
            StepKind::Deviated => 1,
            StepKind::Epsilon => 2,
        })
    }
}

impl StepKindCode {
    /// The kind this code stands for, or `None` for a value C made up.
    pub(crate) const fn kind(self) -> Option<StepKind> {
        match self.0 {
            0 => Some(StepKind::Advanced),
            1 => Some(StepKind::Deviated),
            2 => Some(StepKind::Epsilon),
            _ => None,
        }
    }
}

/// Back to progress 0 with no deviation (the start of an episode). Does nothing for NULL.
///
/// # Safety
/// `monitor` is NULL or a `tp2p_monitor` set up by `tp2p_monitor_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_monitor_reset(monitor: *mut tp2p_monitor) {
    // SAFETY: the caller's contract.
    if let Some(m) = unsafe { storage::monitor_mut(monitor) } {
        m.reset();
    }
}

/// Progress `k`: how many events of `sigma_max` have happened, in order (0 for NULL).
///
/// # Safety
/// `monitor` is NULL or a `tp2p_monitor` set up by `tp2p_monitor_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_monitor_progress(monitor: *const tp2p_monitor) -> u16 {
    // SAFETY: the caller's contract.
    unsafe { storage::monitor(monitor) }.map_or(0, Mon::progress)
}

/// `n`, the length of `sigma_max` (0 for NULL): what `tp2p_shaper_reward` takes as `n`.
///
/// # Safety
/// `monitor` is NULL or a `tp2p_monitor` set up by `tp2p_monitor_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_monitor_len(monitor: *const tp2p_monitor) -> u16 {
    // SAFETY: the caller's contract.
    unsafe { storage::monitor(monitor) }.map_or(0, Mon::len)
}

/// Whether all of `sigma_max` has happened (progress `n`); false for NULL.
///
/// # Safety
/// `monitor` is NULL or a `tp2p_monitor` set up by `tp2p_monitor_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_monitor_done(monitor: *const tp2p_monitor) -> bool {
    // SAFETY: the caller's contract.
    unsafe { storage::monitor(monitor) }.is_some_and(Mon::is_done)
}

/// The number `m` of off-task events so far (saturates at `UINT64_MAX`; 0 for NULL).
///
/// # Safety
/// `monitor` is NULL or a `tp2p_monitor` set up by `tp2p_monitor_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_monitor_deviations(monitor: *const tp2p_monitor) -> u64 {
    // SAFETY: the caller's contract.
    unsafe { storage::monitor(monitor) }.map_or(0, |m| m.state().deviations)
}

/// The event that would advance the monitor, or `TP2P_EPSILON` when done (and for NULL).
///
/// # Safety
/// `monitor` is NULL or a `tp2p_monitor` set up by `tp2p_monitor_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_monitor_expected(monitor: *const tp2p_monitor) -> u16 {
    // SAFETY: the caller's contract.
    unsafe { storage::monitor(monitor) }
        .and_then(Mon::expected)
        .unwrap_or(Event::EPSILON)
        .id()
}

/// The score `f(w) = p^k c^m` of the word read so far (Def. 4.3). It underflows to 0 after some
/// thousands of off-task events: compare long runs with `tp2p_monitor_log_score`. NaN for NULL.
///
/// # Safety
/// `monitor` is NULL or a `tp2p_monitor` set up by `tp2p_monitor_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_monitor_score(monitor: *const tp2p_monitor) -> f64 {
    // SAFETY: the caller's contract.
    unsafe { storage::monitor(monitor) }.map_or(f64::NAN, Mon::score)
}

/// `ln f(w) = k ln p + m ln c`, exact up to one rounding per product for any run length. NaN for
/// NULL.
///
/// # Safety
/// `monitor` is NULL or a `tp2p_monitor` set up by `tp2p_monitor_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_monitor_log_score(monitor: *const tp2p_monitor) -> f64 {
    // SAFETY: the caller's contract.
    unsafe { storage::monitor(monitor) }.map_or(f64::NAN, Mon::log_score)
}
