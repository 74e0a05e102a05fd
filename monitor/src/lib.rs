//! # tp2p-monitor
//!
//! The task monitor of TP2P (Temporal Preferences to Policy): given the top-ranked word of
//! events `sigma_max` learned from human preferences, it scores what a robot does, reports
//! progress through the task, and shapes rewards for a learner. It is `#![no_std]`, never
//! allocates and never panics on any input, so the same file and the same code run in
//! firmware, controllers, trainers and the IPC daemon.
//!
//! ```
//! use tp2p_monitor::{AcceptingWfa, EpisodeEnd, Event, Params, RewardShaper, TaskFile};
//! // The paper's Example 2: sigma_max = (pickup_box, open_door), p = 1.25, c = 0.75.
//! let wfa = AcceptingWfa::new(&[Event::new(0), Event::new(1)], 2, Params::paper())?;
//! let task: TaskFile = TaskFile::new(&["pickup_box", "open_door"], wfa)?;
//! let pickup_box = task.event("pickup_box").unwrap();
//! let open_door = task.event("open_door").unwrap();
//!
//! let shaper = RewardShaper::paper(1.0, 0.1)?;
//! let mut m = task.monitor();
//! let mut total = 0.0;
//! for e in [pickup_box, pickup_box, Event::EPSILON, open_door] {
//!     let step = m.step(e)?;
//!     total += shaper.reward(0.0, &step, m.len(), EpisodeEnd::Running).total();
//! }
//! assert!(m.is_done());
//! assert_eq!(m.score(), 1.171875); // f(pickup_box pickup_box open_door) in the paper
//! assert!((total - 1.9).abs() < 1e-12); // +1 −0.1 +0 +1
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```
//!
//! ## What is here
//! - [`AcceptingWfa`] and [`Monitor`]: the accepting WFA of `sigma_max` (Def. 4.3) compiled to an
//!   O(1) step on integer state (progress `k`, off-task count `m`); log-score derived on demand.
//! - [`DenseWfa`]: any WFA (Def. 4.2) as nalgebra fixed-size matrices, for learned automata and
//!   as the reference the monitor is tested against.
//! - [`RewardShaper`]: Def. 4.7 and potential-based shaping; see [`shaper`] for which to use.
//! - [`Event`], [`EdgeTrigger`], [`RisingEdges`]: event ids with ε, and level-to-edge helpers.
//! - [`TaskFile`]: the postcard task file (`docs/format.md`), loaded without a heap.
//!
//! ## Features
//! - `defmt`: derive `defmt::Format` for the error and report types.
//! - `clap`: derive `clap::ValueEnum` on [`UnknownEvent`] (host tools only; needs `std`).
//!
//! ## MSRV
//! Rust 1.89 (nalgebra 0.35's).
//!
//! ## Differences from the paper
//! The accepting WFA has `n + 1` states, not `n`; the state is a row vector (`tᵀ ← tᵀ T_σ`); events
//! after completion count as off-task (the score keeps falling by `c`).

#![no_std]
#![forbid(unsafe_code)]
#![deny(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::unreachable,
    clippy::todo,
    clippy::unimplemented,
    clippy::panic_in_result_fn
)]
#![warn(clippy::std_instead_of_core, clippy::alloc_instead_of_core)]

// Tests and clap's derive (host tools only) use std.
#[cfg(any(test, feature = "clap"))]
extern crate std;

mod accepting;
mod dense;
mod error;
mod event;
pub mod format;
mod params;
pub mod shaper;

pub use accepting::{AcceptingWfa, Monitor, MonitorState, ScoreChange, Step, StepKind};
pub use dense::DenseWfa;
pub use error::{BuildError, LoadError, ParamError, ShapeError, StepError, StoreError};
pub use event::{EdgeTrigger, Event, RisingEdges, UnknownEvent, UnknownRuleName};
pub use format::{FORMAT_MAGIC, FORMAT_VERSION, TaskFile};
pub use params::Params;
pub use shaper::{EpisodeEnd, Reward, RewardShaper, Shaping};
