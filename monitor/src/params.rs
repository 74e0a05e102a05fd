//! The two weights of the accepting WFA (Def. 4.3): progress factor `p` and stationary factor `c`.
//!
//! This is the one place these names are defined. `p > 1` rewards the next event of
//! `sigma_max`; `0 < c < 1` discounts every other non-ε event. Together they make
//! `f(sigma_max) = p^n` the unique maximum over all words (Lemma 4.4).

/// Validated `(p, c)` with their logarithms, so scores can be derived in the log domain.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Params {
    progress: f64,
    stationary: f64,
    ln_progress: f64,
    ln_stationary: f64,
}

impl Params {
    /// The paper's example values: `p = 1.25`, `c = 0.75` (Example 2).
    pub const PAPER_PROGRESS: f64 = 1.25;
    /// See [`Params::PAPER_PROGRESS`].
    pub const PAPER_STATIONARY: f64 = 0.75;

    /// Validates `p` (finite, `> 1`) and `c` (finite, `0 < c < 1`).
    ///
    /// # Errors
    /// [`ParamError::Progress`](crate::ParamError::Progress) or
    /// [`ParamError::Stationary`](crate::ParamError::Stationary).
    pub fn new(progress: f64, stationary: f64) -> Result<Self, crate::ParamError> {
        // Written so that NaN fails both checks.
        if !(progress.is_finite() && progress > 1.0) {
            return Err(crate::ParamError::Progress);
        }
        if !(stationary.is_finite() && stationary > 0.0 && stationary < 1.0) {
            return Err(crate::ParamError::Stationary);
        }
        Ok(Self {
            progress,
            stationary,
            ln_progress: libm::log(progress),
            ln_stationary: libm::log(stationary),
        })
    }

    /// The paper's example, `p = 1.25`, `c = 0.75`.
    pub fn paper() -> Self {
        // Both constants satisfy `new`'s checks.
        Self {
            progress: Self::PAPER_PROGRESS,
            stationary: Self::PAPER_STATIONARY,
            ln_progress: libm::log(Self::PAPER_PROGRESS),
            ln_stationary: libm::log(Self::PAPER_STATIONARY),
        }
    }

    /// Progress factor `p`.
    pub const fn progress(&self) -> f64 {
        self.progress
    }

    /// Stationary factor `c`.
    pub const fn stationary(&self) -> f64 {
        self.stationary
    }

    /// `ln p`.
    pub const fn ln_progress(&self) -> f64 {
        self.ln_progress
    }

    /// `ln c` (negative).
    pub const fn ln_stationary(&self) -> f64 {
        self.ln_stationary
    }
}

impl Default for Params {
    fn default() -> Self {
        Self::paper()
    }
}
