//! # tp2p-task
//!
//! The task file: compiling `sigma_max` into its accepting WFA `A^max` (paper Def. 4.3),
//! storing it atomically and loading it back through the monitor's own loader, scoring event
//! sequences with the monitor, and drawing the automaton as Graphviz DOT. The stage between
//! ranking (`tp2p-bt`) and every consumer of the monitor (planner, learner, IPC, firmware).
//!
//! For `sigma_max = s_0 … s_{n−1}` the automaton is a chain of states `q0 … qn`, where from
//! `q_i` the event `s_i` moves to `q_{i+1}` with weight `p > 1` and every other event stays
//! with weight `0 < c < 1`, so `f(sigma_max) = p^n` is the unique maximum (Lemma 4.4). The file
//! is the postcard encoding of [`tp2p_monitor::TaskFile`] (`docs/format.md`); everything here
//! goes through the monitor's own `store`/`load`, so the host can never write a file the
//! monitor would read differently.
//!
//! ```
//! use tp2p_monitor::{Params, UnknownEvent};
//! use tp2p_task::compile;
//! let sigma = ["pickup_box".to_owned(), "open_door".to_owned()];
//! let task = compile(&sigma, &[], Params::paper())?;
//! let events = ["pickup_box", "pickup_box", "open_door"].map(str::to_owned);
//! let report = task.score(&events, UnknownEvent::OffTask)?;
//! assert_eq!(report.score, 1.171875); // p·c·p, the paper's Example 2
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The host uses larger capacities ([`HOST_CAPACITY`]) than firmware
//! ([`FIRMWARE_CAPACITY`]); [`Compiled::fits_capacity`] tells whether a firmware monitor with
//! the default capacity will accept a task.

mod compile;
mod dot;
mod example2;
mod file;
mod score;
mod summary;

pub use compile::{
    CapacityWarning, CompileError, Compiled, EncodeError, ListKind, compile, task_from_ranking,
};
pub use dot::dot;
pub use example2::{Example2, Example2Behaviour, Example2Error, example2};
pub use file::{LoadedTask, ReadError, WriteError, check_not_input, read_task, write_atomic};
pub use score::{EPSILON_TOKENS, ScoreReport, ScoreStep, UnknownEvent};
pub use summary::{SigmaEvent, TaskSummary};

use tp2p_monitor::TaskFile;

/// Largest vocabulary and `sigma_max` the host tools handle.
pub const HOST_CAPACITY: usize = 1024;
/// The capacity of a firmware monitor built with the default `TaskFile` type; larger tasks are
/// refused there.
pub const FIRMWARE_CAPACITY: usize = tp2p_monitor::format::DEFAULT_CAPACITY;

/// The task file type the host reads and writes.
pub type HostTask<'a> = TaskFile<'a, HOST_CAPACITY, HOST_CAPACITY>;
