//! `tp2p-label`, the library behind `tp2p label`: a person judges pairs of behaviours (Alg. 1
//! line 2 of the paper: "a person compares pairs of behaviours"), the answers are never lost,
//! and the next pair is the most useful one for finding `sigma_max`, the top word of the
//! Bradley–Terry ranking (Sec. 4.1). The command line and the terminal UI live in the CLI crate
//! (`tp2p-cli`); they, and the simulated human ([`simulated`]), answer through [`Answerer`].
//!
//! - [`rollouts`]: the candidate behaviours, read from a rollouts file (`tp2p-rollout`);
//! - [`posterior`]: a Gaussian posterior over the words' strengths, updated per answer;
//! - [`strategy`]: `random`, `top2`, `infogain`, `thompson`, `auto`;
//! - [`store`]: the durable, append-only answer file (the prefs dataset format);
//! - [`session`]: questions, leases, answers, undo, the stop rule, and the [`Answerer`]
//!   trait through which a simulated human takes the same path as a person;
//! - [`simulated`]: B-Pref's simulated humans, answering from each rollout's hidden return;
//! - [`server`]: the local page (HTTP on 127.0.0.1, a token on every request, limits on every
//!   connection);
//! - [`operator`]: the operator's view of the annotators (answers, `η`, gold accuracy);
//! - [`media`]: the files the page may fetch (videos), by rollout id, regular files only;
//! - [`study`]: how fast each strategy finds the true task, with simulated answers.
//!
//! ```
//! use tp2p_label::posterior::{Outcome, Posterior};
//! let p = Posterior::from_outcomes(3, [Outcome { winner: 2, loser: 0, tie: false }]);
//! assert_eq!(p.leader(), Some(2));
//! ```

pub mod crowd;
pub mod media;
pub mod operator;
pub mod posterior;
pub mod rollouts;
pub mod server;
pub mod session;
pub mod simulated;
pub mod store;
pub mod strategy;
pub mod study;

pub use session::{Answerer, Question, Session, SessionConfig, Status, Stop, Verdict};
pub use strategy::Strategy;
