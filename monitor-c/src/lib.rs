//! # tp2p-monitor-c
//!
//! The C ABI of [`tp2p_monitor`]: the compiled accepting monitor of `sigma_max` (paper Def. 4.3),
//! its task-file loader and reward shaping (Def. 4.7), for firmware and controllers written in C
//! or C++. A thin layer with no logic of its own: every function checks its pointers, calls the
//! Rust monitor and moves the result into C types. The header `include/tp2p_monitor.h` is
//! generated from this crate by cbindgen (`cbindgen.toml`) and checked in; `docs/c.md` is the C
//! API reference made from its comments.
//!
//! - `#![no_std]`, no allocation: the caller owns the storage. `tp2p_task`, `tp2p_monitor` and
//!   `tp2p_shaper` are structs of fixed size and alignment (`TP2P_*_SIZE`, `TP2P_ALIGN`) with
//!   private contents, checked against the Rust types at compile time.
//! - A NULL pointer is an error status (or a documented neutral value), never a crash. No
//!   function panics; the panic handler of the static library (feature `panic-handler`, on by
//!   default) calls C's `abort()`, so a panic could never unwind into C.
//! - Capacity 64 events in `sigma_max` and 64 names, as the Rust default.

#![no_std]
// The C ABI needs raw pointers and `#[unsafe(no_mangle)]`, which the workspace's `unsafe_code =
// "deny"` forbids elsewhere. Here it is allowed; every `unsafe` block is small and says why it
// is sound, and all access to the caller's storage goes through `storage.rs`.
#![allow(unsafe_code)]
#![deny(
    unsafe_op_in_unsafe_fn,
    clippy::undocumented_unsafe_blocks,
    clippy::multiple_unsafe_ops_per_block,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::unreachable,
    clippy::todo
)]

// In the header's order.
mod monitor;
mod shaper;
mod status;
mod storage;
mod task;

pub use monitor::{
    tp2p_monitor_deviations, tp2p_monitor_done, tp2p_monitor_expected, tp2p_monitor_init,
    tp2p_monitor_len, tp2p_monitor_log_score, tp2p_monitor_progress, tp2p_monitor_reset,
    tp2p_monitor_score, tp2p_monitor_step,
};
pub use shaper::{
    tp2p_episode_end_from_flags, tp2p_shaper_paper, tp2p_shaper_potential, tp2p_shaper_reward,
};
pub use status::{StatusCode, tp2p_status, tp2p_status_str};
pub use storage::{
    TP2P_ALIGN, TP2P_MAX_EVENTS, TP2P_MAX_SEQUENCE, TP2P_MONITOR_SIZE, TP2P_MONITOR_WORDS,
    TP2P_SHAPER_SIZE, TP2P_SHAPER_WORDS, TP2P_TASK_SIZE, TP2P_TASK_WORDS, tp2p_monitor,
    tp2p_shaper, tp2p_task,
};
pub use task::{
    tp2p_task_event, tp2p_task_len, tp2p_task_load, tp2p_task_n_events, tp2p_task_name,
    tp2p_task_resolve,
};

/// The empty event ε ("nothing happened this step"): stepping it never changes the monitor.
pub const TP2P_EPSILON: u16 = 0xFFFF;
/// An event outside the task's vocabulary ("the robot did something the task has no name
/// for"): every monitor reads it as off-task (`TP2P_STEP_DEVIATED`, the score falls by c).
/// `tp2p_task_resolve` gives it for unknown names under `TP2P_UNKNOWN_OFF_TASK`.
pub const TP2P_OTHER: u16 = 0xFFFE;
const _: () = assert!(TP2P_EPSILON == ::tp2p_monitor::Event::EPSILON.id());
const _: () = assert!(TP2P_OTHER == ::tp2p_monitor::Event::OTHER.id());

/// What one event did to the monitor.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(non_camel_case_types, reason = "C names")]
pub enum tp2p_step_kind {
    /// The event was the next one of `sigma_max`: progress rose by one, the score by the factor p.
    TP2P_STEP_ADVANCED = 0,
    /// Any other event of the vocabulary (also every event after completion): the score fell by
    /// the factor c.
    TP2P_STEP_DEVIATED = 1,
    /// `TP2P_EPSILON`: nothing changed.
    TP2P_STEP_EPSILON = 2,
}

/// A `tp2p_step_kind` as C stores it: a `uint8_t`, which C may fill with any value.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepKindCode(u8);

/// One step of a monitor: what happened and the progress before and after.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(non_camel_case_types, reason = "C names")]
pub struct tp2p_step {
    /// A `tp2p_step_kind`.
    pub kind: StepKindCode,
    /// Progress before the event.
    pub from: u16,
    /// Progress after the event.
    pub to: u16,
}

/// How an episode step ended, for `tp2p_shaper_reward` (Gymnasium's two flags as one value:
/// `tp2p_episode_end_from_flags`).
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(non_camel_case_types, reason = "C names")]
pub enum tp2p_episode_end {
    /// The episode goes on.
    TP2P_EPISODE_RUNNING = 0,
    /// It ended in a terminal state of the environment (success or failure): the potential
    /// rule takes `Phi = 0` after this step.
    TP2P_EPISODE_TERMINATED = 1,
    /// It was cut off (a time limit) in a state that is not terminal: shaped as if running
    /// (Pardo et al. 2018), so a learner that bootstraps time-outs keeps policy invariance.
    TP2P_EPISODE_TRUNCATED = 2,
}

/// A `tp2p_episode_end` as C passes it: a `uint8_t`, which C may set to any value.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeEndCode(u8);

/// What `tp2p_task_resolve` does with a name outside the task's vocabulary: the project's one
/// rule for unknown event names (`tp2p_monitor::UnknownEvent`).
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(non_camel_case_types, reason = "C names")]
pub enum tp2p_unknown_event {
    /// `TP2P_OTHER`: an off-task event (a deviation). The default.
    TP2P_UNKNOWN_OFF_TASK = 0,
    /// `TP2P_EPSILON`: as if nothing happened.
    TP2P_UNKNOWN_IGNORE = 1,
    /// Refused: `TP2P_ERR_UNKNOWN_NAME`.
    TP2P_UNKNOWN_ERROR = 2,
}

/// A `tp2p_unknown_event` as C passes it: a `uint8_t`, which C may set to any value.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnknownEventCode(u8);

/// A shaped reward, in two parts so a learner can log both: the total is `env + shaping`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(non_camel_case_types, reason = "C names")]
pub struct tp2p_reward {
    /// The environment's reward, as given.
    pub env: f64,
    /// The shaping term.
    pub shaping: f64,
}

/// cbindgen:ignore
#[cfg(all(feature = "panic-handler", not(test)))]
mod panic {
    unsafe extern "C" {
        fn abort() -> !;
    }

    /// No function of this crate panics (no indexing, unwrap or arithmetic that can overflow in
    /// it or in the monitor); should one ever, the C program aborts, as C's `assert` would.
    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
        // SAFETY: `abort` is C's: it takes nothing and never returns.
        unsafe { abort() }
    }

    /// Hosts ship `core` precompiled for unwinding, so its unwind tables name this personality
    /// routine; with panic = "abort" nothing ever unwinds, so it is never called. (Bare-metal
    /// builds compile `core` with panic = "abort" and need none.)
    #[cfg(not(target_os = "none"))]
    #[unsafe(no_mangle)]
    extern "C" fn rust_eh_personality() {}
}
