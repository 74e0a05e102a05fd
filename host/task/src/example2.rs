//! The paper's Example 2 (`sigma_max = pickup_box open_door`, `p = 1.25`, `c = 0.75`),
//! compiled in memory and scored on a few behaviours: `tp2p demo --paper`.

use serde::Serialize;
use tp2p_monitor::Params;

use crate::{CompileError, EncodeError, ScoreReport, TaskSummary, UnknownEvent, compile};

/// One behaviour scored by [`example2`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Example2Behaviour {
    /// What it shows.
    pub note: &'static str,
    /// The events (`ε` for the empty event).
    pub events: Vec<String>,
    /// Its score and progress.
    pub report: ScoreReport,
}

/// Example 2, compiled and scored.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Example2 {
    /// The compiled task.
    pub task: TaskSummary,
    /// Example behaviours and their scores.
    pub behaviours: Vec<Example2Behaviour>,
}

/// Why [`example2`] failed (each would be a bug: the inputs are fixed).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Example2Error {
    /// Compiling failed.
    #[error(transparent)]
    Compile(#[from] CompileError),
    /// Encoding failed.
    #[error(transparent)]
    Encode(#[from] EncodeError),
    /// A fixed event was not in the vocabulary.
    #[error(transparent)]
    Unknown(#[from] UnknownEvent),
}

/// Compiles Example 2 and scores the paper's behaviours and a few more.
///
/// # Errors
/// Only on a bug.
pub fn example2() -> Result<Example2, Example2Error> {
    let sequence = ["pickup_box".to_owned(), "open_door".to_owned()];
    let task = compile(&sequence, &[], Params::paper())?;
    let bytes = task.to_bytes()?;
    let cases: [(&str, &[&str]); 6] = [
        ("sigma_max itself: p^2", &["pickup_box", "open_door"]),
        (
            "one repeat: p·c·p (paper)",
            &["pickup_box", "pickup_box", "open_door"],
        ),
        ("ε changes nothing", &["pickup_box", "ε", "open_door"]),
        ("wrong order", &["open_door", "pickup_box"]),
        ("off-task only", &["open_door"]),
        ("nothing happened", &[]),
    ];
    let mut behaviours = Vec::with_capacity(cases.len());
    for (note, events) in cases {
        let events: Vec<String> = events.iter().map(|&e| e.to_owned()).collect();
        let report = task.score(&events, tp2p_monitor::UnknownEvent::Error)?;
        behaviours.push(Example2Behaviour {
            note,
            events,
            report,
        });
    }
    Ok(Example2 {
        task: task.summary(None, bytes.len()),
        behaviours,
    })
}

/// The inputs are fixed, so each is a bug.
impl tp2p_fault::Classify for Example2Error {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Run
    }
}
