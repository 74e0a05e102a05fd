//! Bradley–Terry inference over pairwise comparisons (paper Sec. 4.1, eq. 5/6).

/// One pairwise outcome between items (indices into the dataset's item list).
///
/// A plain judgment is `weight = 1.0`; a tie is recorded as two comparisons of weight `0.5`,
/// one each way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// Index of the preferred item.
    pub winner: usize,
    /// Index of the rejected item.
    pub loser: usize,
    /// Multiplicity of the outcome (> 0).
    pub weight: f64,
}
