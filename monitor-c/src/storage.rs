//! The caller-owned storage behind `tp2p_task`, `tp2p_monitor` and `tp2p_shaper`: fixed size and
//! alignment, declared in the header, checked against the Rust types at compile time here and
//! against the C compiler's layout in the header. All raw-pointer access to them is in this file.

use core::mem::{align_of, size_of};

use ::tp2p_monitor::{Monitor, RewardShaper, TaskFile};

use crate::tp2p_status;

/// The capacity of this build: events in `sigma_max` and names in the vocabulary (as
/// `tp2p_monitor::format::DEFAULT_CAPACITY`). For a larger one, change it here, set the sizes
/// below to what the compile-time checks ask for and regenerate the header (docs/c.md).
const CAPACITY: usize = 64;

/// The most events a task's vocabulary may have in this build.
pub const TP2P_MAX_EVENTS: u16 = 64;
/// The longest `sigma_max` a task may have in this build.
pub const TP2P_MAX_SEQUENCE: u16 = 64;

/// The alignment (bytes) of `tp2p_task`, `tp2p_monitor` and `tp2p_shaper`.
pub const TP2P_ALIGN: usize = 8;
/// `sizeof(tp2p_task)`: 1208 bytes on 64-bit targets.
#[cfg(target_pointer_width = "64")]
pub const TP2P_TASK_SIZE: usize = 1208;
/// `sizeof(tp2p_task)`: 696 bytes on 32-bit targets (the names are pointers).
#[cfg(not(target_pointer_width = "64"))]
pub const TP2P_TASK_SIZE: usize = 696;
/// `sizeof(tp2p_monitor)`.
pub const TP2P_MONITOR_SIZE: usize = 184;
/// `sizeof(tp2p_shaper)`.
pub const TP2P_SHAPER_SIZE: usize = 32;
/// The length of `tp2p_task`'s private array of `uint64_t`.
pub const TP2P_TASK_WORDS: usize = TP2P_TASK_SIZE / 8;
/// The length of `tp2p_monitor`'s private array of `uint64_t`.
pub const TP2P_MONITOR_WORDS: usize = TP2P_MONITOR_SIZE / 8;
/// The length of `tp2p_shaper`'s private array of `uint64_t`.
pub const TP2P_SHAPER_WORDS: usize = TP2P_SHAPER_SIZE / 8;

/// Storage for one loaded task file (see `tp2p_task_load`). Declare it anywhere (stack, static,
/// inside a struct); its contents are private. It borrows the file's bytes: they must stay
/// valid and unchanged while the task is used. Zeroed storage (a static, `= {0}`) reads as not
/// loaded; a copy (`=`, `memcpy`) is the same task.
#[repr(C)]
#[allow(non_camel_case_types, reason = "C names")]
pub struct tp2p_task {
    _opaque: [u64; TP2P_TASK_WORDS],
}

/// Storage for one monitor (see `tp2p_monitor_init`): the task's automaton and the progress
/// through it. It copies what it needs from the task, so the task and its bytes may go away
/// after `tp2p_monitor_init`. Plain data: a copy (`=`, `memcpy`) is a snapshot of its state
/// (for example to restore it later). Use it only after `tp2p_monitor_init` succeeded.
#[repr(C)]
#[allow(non_camel_case_types, reason = "C names")]
pub struct tp2p_monitor {
    _opaque: [u64; TP2P_MONITOR_WORDS],
}

/// Storage for one reward shaper (see `tp2p_shaper_paper`, `tp2p_shaper_potential`).
#[repr(C)]
#[allow(non_camel_case_types, reason = "C names")]
pub struct tp2p_shaper {
    _opaque: [u64; TP2P_SHAPER_WORDS],
}

pub(crate) type Task = TaskFile<'static, CAPACITY, CAPACITY>;
pub(crate) type Mon = Monitor<CAPACITY>;

/// A value with a marker that says it was set up: storage that is zeroed, or whose last load
/// failed, reads as "not loaded" instead of as a value.
#[repr(C)]
struct Slot<T> {
    marker: u32,
    value: T,
}

const TASK_MARKER: u32 = u32::from_le_bytes(*b"TP2T");
const SHAPER_MARKER: u32 = u32::from_le_bytes(*b"TP2S");

// The header's sizes are the Rust types' exactly (a mismatch names both numbers), and the
// storage is aligned for them. The header checks the C side the same way.
const _: [(); TP2P_TASK_SIZE] = [(); size_of::<Slot<Task>>()];
const _: [(); TP2P_MONITOR_SIZE] = [(); size_of::<Mon>()];
const _: [(); TP2P_SHAPER_SIZE] = [(); size_of::<Slot<RewardShaper>>()];
const _: () = assert!(size_of::<tp2p_task>() == TP2P_TASK_SIZE);
const _: () = assert!(size_of::<tp2p_monitor>() == TP2P_MONITOR_SIZE);
const _: () = assert!(size_of::<tp2p_shaper>() == TP2P_SHAPER_SIZE);
const _: () = assert!(align_of::<tp2p_task>() == TP2P_ALIGN);
const _: () = assert!(align_of::<Slot<Task>>() <= TP2P_ALIGN);
const _: () = assert!(align_of::<Mon>() <= TP2P_ALIGN);
const _: () = assert!(align_of::<Slot<RewardShaper>>() <= TP2P_ALIGN);
const _: () = assert!(CAPACITY == TP2P_MAX_EVENTS as usize);
const _: () = assert!(CAPACITY == TP2P_MAX_SEQUENCE as usize);

/// The marker of a `Slot` (`repr(C)`: the first field).
fn marker<T>(slot: *mut Slot<T>) -> *mut u32 {
    slot.cast()
}

/// The value of a `Slot` (no dereference: only an address).
fn value<T>(slot: *mut Slot<T>) -> *mut T {
    slot.wrapping_byte_add(core::mem::offset_of!(Slot<T>, value))
        .cast()
}

/// Writes `value` and `mark` into `slot`, or marks it empty for `None`.
///
/// # Safety
/// `slot` is non-NULL, aligned and writable for a `Slot<T>`.
unsafe fn set_slot<T>(slot: *mut Slot<T>, mark: u32, v: Option<T>) {
    // SAFETY: writable (the caller's contract). Raw writes: the old contents are never read or
    // dropped (neither `Task` nor `RewardShaper` has drop glue).
    unsafe { marker(slot).write(0) };
    if let Some(v) = v {
        // SAFETY: as above.
        unsafe { value(slot).write(v) };
        // SAFETY: as above; the marker goes last, after a valid value.
        unsafe { marker(slot).write(mark) };
    }
}

/// The value in `slot` if its marker is `mark`.
///
/// # Errors
/// `TP2P_ERR_NULL` for NULL, `TP2P_ERR_NOT_LOADED` for another marker.
///
/// # Safety
/// `slot` is NULL or aligned and readable for a `Slot<T>`; `'a` does not outlive it.
unsafe fn get_slot<'a, T>(slot: *const Slot<T>, mark: u32) -> Result<&'a T, tp2p_status> {
    if slot.is_null() {
        return Err(tp2p_status::TP2P_ERR_NULL);
    }
    // SAFETY: non-NULL, aligned and readable (the caller's contract); only the marker is read.
    if unsafe { marker(slot.cast_mut()).read() } != mark {
        return Err(tp2p_status::TP2P_ERR_NOT_LOADED);
    }
    // SAFETY: the marker is written only after a valid value (`set_slot`).
    Ok(unsafe { &*value(slot.cast_mut()) })
}

/// Writes `v` into `task` and marks it loaded, or marks it not loaded for `None`.
///
/// # Safety
/// `task` is non-NULL, aligned and writable for `TP2P_TASK_SIZE` bytes.
pub(crate) unsafe fn set_task(task: *mut tp2p_task, v: Option<Task>) {
    // SAFETY: the caller's contract; the size and alignment are checked above.
    unsafe { set_slot(task.cast::<Slot<Task>>(), TASK_MARKER, v) };
}

/// The task behind `task`.
///
/// # Errors
/// `TP2P_ERR_NULL` for NULL, `TP2P_ERR_NOT_LOADED` unless the last `tp2p_task_load` succeeded.
///
/// # Safety
/// `task` is NULL or points to a `tp2p_task` (aligned, readable). The `'a` the caller picks must
/// not outlive the storage or the bytes the task was loaded from.
pub(crate) unsafe fn task<'a>(task: *const tp2p_task) -> Result<&'a Task, tp2p_status> {
    // SAFETY: the caller's contract.
    unsafe { get_slot(task.cast::<Slot<Task>>(), TASK_MARKER) }
}

/// Writes a new monitor into `monitor`.
///
/// # Safety
/// `monitor` is non-NULL, aligned and writable for `TP2P_MONITOR_SIZE` bytes.
pub(crate) unsafe fn set_monitor(monitor: *mut tp2p_monitor, value: Mon) {
    // SAFETY: valid for a write of `Mon` (size and alignment checked above); nothing is dropped.
    unsafe { monitor.cast::<Mon>().write(value) };
}

/// The monitor behind `monitor`, or `None` for NULL.
///
/// # Safety
/// `monitor` is NULL or points to a `tp2p_monitor` set up by `tp2p_monitor_init`, not used
/// through any other pointer while the reference lives.
pub(crate) unsafe fn monitor_mut<'a>(monitor: *mut tp2p_monitor) -> Option<&'a mut Mon> {
    // SAFETY: the caller's contract; `as_mut` maps NULL to `None`.
    unsafe { monitor.cast::<Mon>().as_mut() }
}

/// Shared access to the monitor behind `monitor`, or `None` for NULL.
///
/// # Safety
/// As [`monitor_mut`], for reading.
pub(crate) unsafe fn monitor<'a>(monitor: *const tp2p_monitor) -> Option<&'a Mon> {
    // SAFETY: the caller's contract; `as_ref` maps NULL to `None`.
    unsafe { monitor.cast::<Mon>().as_ref() }
}

/// Writes `v` into `shaper` and marks it set up, or marks it not set up for `None`.
///
/// # Safety
/// `shaper` is non-NULL, aligned and writable for `TP2P_SHAPER_SIZE` bytes.
pub(crate) unsafe fn set_shaper(shaper: *mut tp2p_shaper, v: Option<RewardShaper>) {
    // SAFETY: the caller's contract; the size and alignment are checked above.
    unsafe { set_slot(shaper.cast::<Slot<RewardShaper>>(), SHAPER_MARKER, v) };
}

/// The shaper behind `shaper`.
///
/// # Errors
/// `TP2P_ERR_NULL` for NULL, `TP2P_ERR_NOT_LOADED` unless set up by `tp2p_shaper_*`.
///
/// # Safety
/// `shaper` is NULL or points to a `tp2p_shaper` (aligned, readable).
pub(crate) unsafe fn shaper<'a>(
    shaper: *const tp2p_shaper,
) -> Result<&'a RewardShaper, tp2p_status> {
    // SAFETY: the caller's contract.
    unsafe { get_slot(shaper.cast::<Slot<RewardShaper>>(), SHAPER_MARKER) }
}
