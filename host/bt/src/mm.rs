//! `choix.mm_pairwise`: Hunter's (2004) MM algorithm, with SQUAREM acceleration.
//!
//! One MM map `f(θ)` is exactly choix's update (choix 0.4.1, `mm.py` / `utils.py`):
//! 1. `w = exp_transform(θ)`: `w_i = n · exp(θ_i) / Σ_j exp(θ_j)` (we shift by the max instead
//!    of the mean before exponentiating; the normalised result is the same, without overflow);
//! 2. `W_i` = weighted wins of `i`, `D_i = Σ_{comparisons ∋ i} weight / (w_winner + w_loser)`;
//! 3. `θ' = log((W + α) / (D + α))`, centred (`log_transform`).
//!
//! choix iterates `θ ← f(θ)` until the mean absolute change is `<= tol`. We look for the same
//! fixed point with SQUAREM (Varadhan & Roland 2008, scheme S3): from `θ`, `f(θ)` and
//! `f(f(θ))`, take `r = f(θ) − θ`, `v = f(f(θ)) − 2f(θ) + θ`, step length
//! `s = −‖r‖/‖v‖` (clamped to `<= −1`; `s = −1` is two plain MM steps), extrapolate
//! `θ − 2sr + s²v` and stabilise with one more MM map. The extrapolated point is kept only if its
//! MM residual `‖f(x) − x‖₁/n` is no larger than that of `f(θ)`; otherwise we fall back to the
//! plain MM iterates. Convergence is tested exactly as in choix — on consecutive MM iterates
//! `x` and `f(x)`, returning `f(x)` — so the result is a choix fixed point to within `tol`.
//! `iterations` counts MM map evaluations (choix's iteration unit); `max_iter` caps them.

use super::data::{Aggregated, centre, mean_abs_diff};
use super::{FitError, FitParams, Method, Termination};

/// Outcome of [`run`]: scores, MM evaluations, termination, final mean absolute change.
pub(crate) type Outcome = (Vec<f64>, usize, Termination, f64);

struct MmMap<'a> {
    agg: &'a Aggregated,
    alpha: f64,
    w: Vec<f64>,
    denom: Vec<f64>,
    evals: usize,
}

impl MmMap<'_> {
    /// `out = f(theta)`; returns the mean absolute change `‖out − theta‖₁ / n`.
    fn apply(&mut self, theta: &[f64], out: &mut [f64]) -> Result<f64, FitError> {
        self.evals += 1;
        let n = self.agg.n_items;
        let max = theta.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut sum = 0.0;
        for (w, &t) in self.w.iter_mut().zip(theta) {
            *w = (t - max).exp();
            sum += *w;
        }
        let scale = n as f64 / sum;
        for w in &mut self.w {
            *w *= scale;
        }
        self.denom.iter_mut().for_each(|d| *d = 0.0);
        for p in &self.agg.pairs {
            let v = (p.wij + p.wji) / (self.w[p.i] + self.w[p.j]);
            self.denom[p.i] += v;
            self.denom[p.j] += v;
        }
        for ((o, &wins), &d) in out.iter_mut().zip(&self.agg.wins).zip(&self.denom) {
            *o = ((wins + self.alpha) / (d + self.alpha)).ln();
        }
        centre(out);
        if out.iter().any(|x| !x.is_finite()) {
            return Err(FitError::NonFinite {
                method: Method::Mm,
                iteration: self.evals,
            });
        }
        Ok(mean_abs_diff(out, theta))
    }
}

fn norm2(x: impl Iterator<Item = f64>) -> f64 {
    x.map(|v| v * v).sum::<f64>().sqrt()
}

/// SQUAREM's step length `s = −‖r‖/‖v‖`, with `r = f(θ) − θ` and `v = f(f(θ)) − 2 f(θ) + θ`.
fn step_length(theta: &[f64], f1: &[f64], f2: &[f64]) -> f64 {
    let r_norm = norm2(f1.iter().zip(theta).map(|(a, b)| a - b));
    let v_norm = norm2(
        f2.iter()
            .zip(f1)
            .zip(theta)
            .map(|((c, b), a)| c - 2.0 * b + a),
    );
    -(r_norm / v_norm)
}

/// SQUAREM's extrapolated point `θ − 2 s r + s² v`, centred, into `cand`.
fn extrapolate(theta: &[f64], f1: &[f64], f2: &[f64], s: f64, cand: &mut [f64]) {
    for k in 0..cand.len() {
        let r = f1[k] - theta[k];
        let v = f2[k] - 2.0 * f1[k] + theta[k];
        cand[k] = theta[k] - 2.0 * s * r + s * s * v;
    }
    centre(cand);
}

/// Runs MM/SQUAREM from `start` (θ = 0 for a fit from scratch).
pub(crate) fn run(
    agg: &Aggregated,
    params: &FitParams,
    start: Vec<f64>,
) -> Result<Outcome, FitError> {
    let n = agg.n_items;
    let tol = params.tol;
    let max_iter = params.max_iter;
    let mut map = MmMap {
        agg,
        alpha: params.alpha,
        w: vec![0.0; n],
        denom: vec![0.0; n],
        evals: 0,
    };
    // Stop rule shared by every evaluation: `x → f(x)` with change `delta`.
    let done = |evals: usize, delta: f64| -> Option<Termination> {
        if delta <= tol {
            Some(Termination::Converged)
        } else if evals >= max_iter {
            Some(Termination::MaxIterations)
        } else {
            None
        }
    };

    let mut theta = start;
    let mut f1 = vec![0.0; n];
    let mut f2 = vec![0.0; n];
    let mut cand = vec![0.0; n];
    let mut stab = vec![0.0; n];
    let mut f_stab = vec![0.0; n];

    let res = map.apply(&theta, &mut f1)?;
    if let Some(t) = done(map.evals, res) {
        return Ok((f1, map.evals, t, res));
    }
    loop {
        // Invariant: f1 = f(theta), ‖f1 − theta‖₁/n > tol, evals < max_iter.
        let res2 = map.apply(&f1, &mut f2)?;
        if let Some(t) = done(map.evals, res2) {
            return Ok((f2, map.evals, t, res2));
        }
        let s = step_length(&theta, &f1, &f2);
        if !(s.is_finite() && s < -1.0) {
            // Plain MM: theta ← f(theta).
            std::mem::swap(&mut theta, &mut f1);
            std::mem::swap(&mut f1, &mut f2);
            continue;
        }
        extrapolate(&theta, &f1, &f2, s, &mut cand);
        let accepted = cand.iter().all(|x| x.is_finite());
        if accepted {
            let res_c = map.apply(&cand, &mut stab)?;
            if let Some(t) = done(map.evals, res_c) {
                return Ok((stab, map.evals, t, res_c));
            }
            let res_s = map.apply(&stab, &mut f_stab)?;
            if let Some(t) = done(map.evals, res_s) {
                return Ok((f_stab, map.evals, t, res_s));
            }
            if res_s <= res2 {
                std::mem::swap(&mut theta, &mut stab);
                std::mem::swap(&mut f1, &mut f_stab);
                continue;
            }
        }
        // Fallback: keep the plain iterates (theta ← f(theta), f1 ← f(f(theta))).
        std::mem::swap(&mut theta, &mut f1);
        std::mem::swap(&mut f1, &mut f2);
    }
}
