//! Helpers shared by the dataset tests.

use tp2p_prefs::{Dataset, Judgment};

/// Judgments without their line numbers (which differ between formats and after rewriting).
pub(crate) fn unlined(d: &Dataset) -> Vec<Judgment> {
    d.judgments()
        .iter()
        .map(|j| Judgment {
            line: 0,
            ..j.clone()
        })
        .collect()
}
