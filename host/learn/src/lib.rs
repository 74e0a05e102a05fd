//! # tp2p-learn
//!
//! The stochastic branch of TP2P's Algorithm 1 (lines 8–11): a robot whose actions slip learns
//! on the **product** of its environment with the accepting WFA of `sigma_max` (Def. 4.5), paid
//! the environment's reward plus a shaping term from the monitor (Def. 4.7, or potential-based).
//!
//! - [`Env`] is any stochastic labelled environment with a new layout per episode
//!   ([`WarehouseEnv`] is the warehouse's); [`Product`] pairs it with a [`Task`]'s monitor for
//!   one [`Arm`].
//! - [`ppo`]: PPO with torch-ac's defaults on a hand-written MLP ([`nn`]); [`tabular`]:
//!   Q-learning on (observation, WFA state), optionally with counterfactual experiences (CRM).
//! - [`run()`] trains one arm and evaluates it on held-out layouts; [`study`] runs arms × seeds
//!   on all cores and writes the table and the figure (Fig. 4 of the paper, with ablations).
//!
//! ```
//! use tp2p_learn::{Arm, Corridor, RunSpec, Task, run};
//! use tp2p_monitor::{AcceptingWfa, Event, Params};
//! // Reach the left end, then the right end; the observation is only the position.
//! let env = Corridor::new(7, 60, 0.0);
//! let wfa = AcceptingWfa::new(&[Event::new(0), Event::new(1)], 2, Params::paper())?;
//! let task = Task::new(vec!["left_end".into(), "right_end".into()], wfa);
//! let spec = RunSpec { arm: Arm::WfaPaper, frames: 4096, eval_layouts: 10, ..RunSpec::default() };
//! let report = run(&env, Some(&task), &spec, |_| {})?;
//! assert_eq!(report.frames, 4096);
//! assert!(report.success_rate >= 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Differences from the paper and from torch-ac
//! - An MLP (64-64 tanh, one trunk for policy and value) on the flattened observation instead
//!   of torch-ac's CNN: it learns the warehouse in the pilot and is cheap on a CPU.
//! - The 4 environments are stepped in turn in one thread; runs, not environments, use the
//!   cores (one run per core in a study), which is what makes the study fast.
//! - Advantages are not normalised, as in torch-ac; time-outs are bootstrapped (unlike
//!   torch-ac, as Stable-Baselines3 does), see [`ppo`].

mod batch;
mod env;
pub mod figure;
mod gemm;
pub mod nn;
pub mod ppo;
mod product;
mod run;
pub mod study;
pub mod tabular;
pub mod vector;
mod warehouse;

pub use batch::{ProductEnvs, Products};
pub use env::{Corridor, Env, Outcome};
pub use ppo::{PpoConfig, Progress};
pub use product::{Arm, CAPACITY, Product, ProductStep, ShapingParams, Task, TaskState};
pub(crate) use run::train_layout;
pub use run::{
    Evaluation, Learner, RunReport, RunSpec, TRAIN_LAYOUT_FLOOR, evaluate, frames_to_90, run,
    run_ppo,
};
pub use tabular::QConfig;
pub use warehouse::WarehouseEnv;

/// Why a run cannot start or a study cannot be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LearnError {
    /// The arm needs a task (a WFA) and none was given.
    #[error("arm `{0}` needs a task (a WFA), but none was given")]
    NoTask(Arm),
    /// `sigma_max` names an event the environment never emits.
    #[error("sigma_max names `{event}`, which the environment never emits (it emits: {known})")]
    UnknownEvent {
        /// The event.
        event: String,
        /// What the environment emits.
        known: String,
    },
    /// The environment emits event names the task does not know, and the rule refuses them
    /// ([`tp2p_monitor::UnknownEvent::Error`]).
    #[error(
        "the environment emits {events}, which the task's vocabulary lacks (it has: {known}); \
         choose off-task or ignore for events outside the vocabulary"
    )]
    OutsideVocabulary {
        /// The names refused.
        events: String,
        /// The vocabulary.
        known: String,
    },
    /// An environment failed during a step or a reset.
    #[error("the environment failed")]
    Step(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The shaping constants are invalid.
    #[error("invalid shaping constants: {0}")]
    Shaping(tp2p_monitor::ShapeError),
    /// More evaluation layouts than the held-out range holds.
    #[error("{0} evaluation layouts: at most {max} (layout seeds from {max} on are for training)", max = TRAIN_LAYOUT_FLOOR)]
    EvalLayouts(u64),
    /// The environment refused its settings.
    #[error("invalid environment settings")]
    Env(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// Writing an output file failed.
    #[error("cannot write {}", path.display())]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A study's gathered runs are not its jobs.
    #[error(transparent)]
    Gather(study::GatherError),
    /// Drawing the figure failed.
    #[error("cannot draw {path}: {message}")]
    Figure {
        /// The file.
        path: std::path::PathBuf,
        /// What the plotting library said.
        message: String,
    },
}

/// The learner's settings are the input's fault; its files and figure are the run's.
impl tp2p_fault::Classify for LearnError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Write { source, .. } => tp2p_fault::Fault::of_read(source),
            Self::Figure { .. } => tp2p_fault::Fault::Run,
            _ => tp2p_fault::Fault::Input,
        }
    }
}
