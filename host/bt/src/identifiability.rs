//! Does the maximum-likelihood Bradley–Terry estimate exist?
//!
//! Zermelo (1929) and Ford (1957): the BT likelihood has a finite maximiser, unique up to a
//! common shift, iff for every split of the items into two non-empty groups some item of each
//! group beats some item of the other — i.e. iff the directed "beat" graph (an edge
//! winner → loser per comparison) is strongly connected. If it is not, the items of a source
//! component can be pushed to +∞ without ever lowering the likelihood: the MLE does not exist,
//! and any finite ranking comes from the prior (α > 0).

use petgraph::algo::{connected_components, tarjan_scc};
use petgraph::graph::{DiGraph, NodeIndex};
use serde::Serialize;

use super::Comparison;

/// Structure of the comparison data relevant to identifiability (see the module docs).
///
/// Only valid comparisons (both items in range, distinct, weight finite and > 0) are used; the
/// others are counted in `ignored_comparisons` ([`crate::fit`] rejects them with an error).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Identifiability {
    /// Number of items.
    pub n_items: usize,
    /// Valid comparisons used.
    pub n_comparisons: usize,
    /// Comparisons skipped because they are invalid.
    pub ignored_comparisons: usize,
    /// Items that appear in at least one comparison.
    pub n_judged: usize,
    /// Judged items that never lose (their MLE is +∞ unless nothing else is judged).
    pub never_lose: Vec<usize>,
    /// Judged items that never win (their MLE is −∞).
    pub never_win: Vec<usize>,
    /// Items in no comparison (their score is the prior's, 0).
    pub unjudged: Vec<usize>,
    /// Strongly connected components of the beat graph over the judged items.
    pub n_strong_components: usize,
    /// Those components (each sorted, ordered by smallest item), judged items only.
    pub strong_components: Vec<Vec<usize>>,
    /// Weakly connected components over the judged items (groups never compared to each other).
    pub n_weak_components: usize,
    /// The MLE exists over the judged items: the beat graph restricted to them is strongly
    /// connected (and there is at least one comparison).
    pub mle_exists: bool,
}

impl Identifiability {
    /// Whether the MLE over *all* `n_items` exists: the judged items' beat graph is strongly
    /// connected and no item is left unjudged (an unjudged item's θ is undefined). This is the
    /// condition `fit` checks for α = 0.
    pub fn has_mle(&self) -> bool {
        self.mle_exists && self.unjudged.is_empty()
    }

    /// One-line human-readable diagnosis, used in [`crate::FitError::NoMle`].
    pub fn explain(&self) -> String {
        self.explain_with(|i| i.to_string())
    }

    /// [`Identifiability::explain`] with items named by `label` (e.g. their words).
    pub fn explain_with(&self, label: impl Fn(usize) -> String) -> String {
        let list = |items: &[usize]| -> String {
            const SHOWN: usize = 10;
            let mut s: Vec<String> = items.iter().take(SHOWN).map(|&i| label(i)).collect();
            if items.len() > SHOWN {
                s.push(format!("… ({} in all)", items.len()));
            }
            s.join(", ")
        };
        let mut parts = Vec::new();
        if self.n_comparisons == 0 {
            parts.push("there are no comparisons".to_owned());
        }
        if !self.never_lose.is_empty() {
            parts.push(format!("items never losing: [{}]", list(&self.never_lose)));
        }
        if !self.never_win.is_empty() {
            parts.push(format!("items never winning: [{}]", list(&self.never_win)));
        }
        if !self.unjudged.is_empty() {
            parts.push(format!(
                "items in no comparison: [{}]",
                list(&self.unjudged)
            ));
        }
        if self.n_strong_components > 1 {
            parts.push(format!(
                "the beat graph has {} strongly connected components (needs 1)",
                self.n_strong_components
            ));
        }
        if self.n_weak_components > 1 {
            parts.push(format!(
                "{} groups of items are never compared with each other",
                self.n_weak_components
            ));
        }
        if parts.is_empty() {
            "the beat graph is strongly connected: the MLE exists".to_owned()
        } else {
            parts.join("; ")
        }
    }
}

/// Analyses the beat graph of `comparisons` over `n_items` items (see [`Identifiability`]).
pub fn check_identifiability(n_items: usize, comparisons: &[Comparison]) -> Identifiability {
    let mut graph: DiGraph<(), ()> = DiGraph::with_capacity(n_items, comparisons.len());
    for _ in 0..n_items {
        graph.add_node(());
    }
    let mut won = vec![false; n_items];
    let mut lost = vec![false; n_items];
    let mut n_comparisons = 0;
    for c in comparisons {
        let valid = c.winner < n_items
            && c.loser < n_items
            && c.winner != c.loser
            && c.weight.is_finite()
            && c.weight > 0.0;
        if !valid {
            continue;
        }
        n_comparisons += 1;
        won[c.winner] = true;
        lost[c.loser] = true;
        graph.add_edge(NodeIndex::new(c.winner), NodeIndex::new(c.loser), ());
    }
    let judged: Vec<bool> = won.iter().zip(&lost).map(|(w, l)| *w || *l).collect();
    let never_lose = (0..n_items).filter(|&i| judged[i] && !lost[i]).collect();
    let never_win = (0..n_items).filter(|&i| judged[i] && !won[i]).collect();
    let unjudged: Vec<usize> = (0..n_items).filter(|&i| !judged[i]).collect();
    let n_judged = n_items - unjudged.len();

    let mut strong_components: Vec<Vec<usize>> = tarjan_scc(&graph)
        .into_iter()
        .map(|comp| {
            let mut items: Vec<usize> = comp.into_iter().map(NodeIndex::index).collect();
            items.sort_unstable();
            items
        })
        .filter(|items| items.first().is_some_and(|&i| judged[i]))
        .collect();
    strong_components.sort_unstable_by_key(|items| items.first().copied());
    let n_strong_components = strong_components.len();
    // Each unjudged item is an isolated node, i.e. its own weak component.
    let n_weak_components = connected_components(&graph) - unjudged.len();
    Identifiability {
        n_items,
        n_comparisons,
        ignored_comparisons: comparisons.len() - n_comparisons,
        n_judged,
        never_lose,
        never_win,
        unjudged,
        n_strong_components,
        strong_components,
        n_weak_components,
        mle_exists: n_comparisons > 0 && n_strong_components == 1,
    }
}
