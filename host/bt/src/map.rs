//! `choix.opt_pairwise`: minimiser of `F(θ) = α·Σθ² − Σ weight·log σ(θ_w − θ_l)`.
//!
//! choix hands this objective to scipy's Newton-CG with a dense Hessian. We run the same
//! Newton method without ever forming an `n × n` matrix: over the aggregated pairs, the Hessian
//! is `H = 2αI + Σ_{i<j} c_ij (e_i − e_j)(e_i − e_j)ᵀ` with `c_ij = (w_ij + w_ji) p(1 − p)`,
//! `p = σ(θ_i − θ_j)`, so `Hv` costs one sweep over the pairs. Each Newton system `H d = −g` is
//! solved inexactly by conjugate gradients preconditioned with `diag(H)` (forcing term
//! `min(0.5, √‖g‖)·‖g‖`, as scipy), followed by a backtracking Armijo line search.
//! For α = 0 (only reached when the MLE exists) `H` is singular along `1`; the gradient is
//! orthogonal to `1`, and we project each step onto `Σθ = 0`.
//!
//! Stopping follows scipy's `xtol` (which choix's `tol` sets): converged when the mean absolute
//! Newton update `‖Δθ‖₁ / n` is `<= tol`, or when every gradient component is at the round-off
//! level of its sum (`64ε·(weight of the item's comparisons + 1)`), where a further step would
//! only amplify noise; `final_delta` is then the last step actually taken.

use super::data::{Aggregated, centre, sigmoid};
use super::{FitError, FitParams, Method, Termination};

/// Outcome: scores, Newton steps, termination, final mean absolute change.
pub(crate) type Outcome = (Vec<f64>, usize, Termination, f64);

/// `F(θ)` (negative penalised log-likelihood).
fn objective(agg: &Aggregated, alpha: f64, theta: &[f64]) -> f64 {
    alpha * theta.iter().map(|t| t * t).sum::<f64>() - agg.log_likelihood(theta)
}

/// Gradient of `F` into `g` and pair curvatures `c_ij` into `curv`.
fn gradient(agg: &Aggregated, alpha: f64, theta: &[f64], g: &mut [f64], curv: &mut [f64]) {
    for (gi, &t) in g.iter_mut().zip(theta) {
        *gi = 2.0 * alpha * t;
    }
    for (p, c) in agg.pairs.iter().zip(curv.iter_mut()) {
        let prob = sigmoid(theta[p.i] - theta[p.j]);
        let total = p.wij + p.wji;
        // d/dθ_i of −[w_ij log p + w_ji log(1 − p)] = total·p − w_ij.
        let gi = total * prob - p.wij;
        g[p.i] += gi;
        g[p.j] -= gi;
        *c = total * prob * (1.0 - prob);
    }
}

/// `out = H v`.
pub(crate) fn hess_vec(agg: &Aggregated, alpha: f64, curv: &[f64], v: &[f64], out: &mut [f64]) {
    for (o, &x) in out.iter_mut().zip(v) {
        *o = 2.0 * alpha * x;
    }
    for (p, &c) in agg.pairs.iter().zip(curv) {
        let d = c * (v[p.i] - v[p.j]);
        out[p.i] += d;
        out[p.j] -= d;
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Workspace of the preconditioned CG solve.
struct Cg {
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    hp: Vec<f64>,
    diag: Vec<f64>,
    /// Project onto `Σz = 0` (α = 0).
    project: bool,
}

impl Cg {
    fn new(n: usize, project: bool) -> Self {
        Self {
            r: vec![0.0; n],
            z: vec![0.0; n],
            p: vec![0.0; n],
            hp: vec![0.0; n],
            diag: vec![0.0; n],
            project,
        }
    }

    /// `z = diag⁻¹ r`, projected onto `Σz = 0` when `H` is singular along `1` (α = 0), which
    /// keeps the CG iterates in the subspace where `H` is positive definite.
    fn precondition(&mut self, project: bool) {
        for ((z, r), d) in self.z.iter_mut().zip(&self.r).zip(&self.diag) {
            *z = r / d;
        }
        if project {
            centre(&mut self.z);
        }
    }

    /// Approximately solves `H d = −g` (relative residual `eta`), at most `max_cg` steps.
    fn solve(
        &mut self,
        agg: &Aggregated,
        alpha: f64,
        curv: &[f64],
        g: &[f64],
        eta: f64,
        d: &mut [f64],
    ) {
        let project = self.project;
        let n = g.len();
        self.diag.iter_mut().for_each(|x| *x = 2.0 * alpha);
        for (p, &c) in agg.pairs.iter().zip(curv) {
            self.diag[p.i] += c;
            self.diag[p.j] += c;
        }
        for x in &mut self.diag {
            // Unjudged items with α = 0 cannot reach here (NoMle); guard anyway.
            if x.is_nan() || *x <= f64::MIN_POSITIVE {
                *x = 1.0;
            }
        }
        d.fill(0.0);
        for (r, &gi) in self.r.iter_mut().zip(g) {
            *r = -gi;
        }
        let r0 = dot(&self.r, &self.r).sqrt();
        if r0 == 0.0 {
            return;
        }
        self.precondition(project);
        self.p.copy_from_slice(&self.z);
        let mut rz = dot(&self.r, &self.z);
        let max_cg = 2 * n + 10;
        for _ in 0..max_cg {
            hess_vec(agg, alpha, curv, &self.p, &mut self.hp);
            let php = dot(&self.p, &self.hp);
            if php.is_nan() || php <= 0.0 {
                break;
            }
            let step = rz / php;
            for (di, pi) in d.iter_mut().zip(&self.p) {
                *di += step * pi;
            }
            for (ri, hpi) in self.r.iter_mut().zip(&self.hp) {
                *ri -= step * hpi;
            }
            if dot(&self.r, &self.r).sqrt() <= eta * r0 {
                break;
            }
            self.precondition(project);
            let rz_new = dot(&self.r, &self.z);
            let beta = rz_new / rz;
            rz = rz_new;
            for (pi, zi) in self.p.iter_mut().zip(&self.z) {
                *pi = zi + beta * *pi;
            }
        }
    }
}

/// Per item, the total weight of its comparisons: the scale of the round-off in its gradient.
fn weight_scale(agg: &Aggregated) -> Vec<f64> {
    agg.wins
        .iter()
        .zip(&agg.losses)
        .map(|(w, l)| w + l)
        .collect()
}

/// At the optimum to working precision, the gradient is round-off in sums of `O(weight)`
/// terms; a Newton step from there would only amplify that noise.
fn at_noise_floor(grad: &[f64], weight_scale: &[f64], theta: &[f64], alpha: f64) -> bool {
    grad.iter()
        .zip(weight_scale)
        .zip(theta)
        .all(|((gi, s), t)| gi.abs() <= 64.0 * f64::EPSILON * (s + 2.0 * alpha * t.abs() + 1.0))
}

/// Inexact Newton direction `dir ≈ −H⁻¹ g` (relative residual `min(0.5, √‖g‖)`, as scipy),
/// projected onto `Σθ = 0` when α = 0; returns the slope `g·dir`.
fn newton_direction(
    cg: &mut Cg,
    agg: &Aggregated,
    alpha: f64,
    curv: &[f64],
    grad: &[f64],
    dir: &mut [f64],
) -> f64 {
    let gnorm = dot(grad, grad).sqrt();
    let eta = gnorm.sqrt().min(0.5);
    cg.solve(agg, alpha, curv, grad, eta, dir);
    if alpha == 0.0 {
        centre(dir);
    }
    dot(grad, dir)
}

/// Backtracking Armijo search along `dir` from `theta` (objective `f`, slope `g·dir`); the
/// small absolute slack absorbs round-off in F near the optimum. Leaves the accepted point in
/// `trial` and returns its step length and objective, or `None` after 60 halvings.
fn line_search(
    agg: &Aggregated,
    alpha: f64,
    theta: &[f64],
    dir: &[f64],
    f: f64,
    slope: f64,
    trial: &mut [f64],
) -> Option<(f64, f64)> {
    let slack = 1e-13 * (1.0 + f.abs());
    let mut t = 1.0;
    for _ in 0..60 {
        for ((x, th), di) in trial.iter_mut().zip(theta).zip(dir) {
            *x = th + t * di;
        }
        let f_new = objective(agg, alpha, trial);
        if f_new.is_finite() && f_new <= f + 1e-4 * t * slope + slack {
            return Some((t, f_new));
        }
        t *= 0.5;
    }
    None
}

/// Centres `theta` (the reported scores) and packs the outcome.
fn finish(mut theta: Vec<f64>, iterations: usize, termination: Termination, delta: f64) -> Outcome {
    centre(&mut theta);
    (theta, iterations, termination, delta)
}

/// Runs Newton-CG from θ = 0.
pub(crate) fn run(agg: &Aggregated, params: &FitParams) -> Result<Outcome, FitError> {
    let n = agg.n_items;
    let alpha = params.alpha;
    let mut theta = vec![0.0; n];
    let mut trial = vec![0.0; n];
    let mut grad = vec![0.0; n];
    let mut dir = vec![0.0; n];
    let mut curv = vec![0.0; agg.pairs.len()];
    let mut cg = Cg::new(n, alpha == 0.0);
    let mut f = objective(agg, alpha, &theta);
    let mut iterations = 0;
    let mut last_delta = 0.0;
    let weight_scale = weight_scale(agg);
    loop {
        gradient(agg, alpha, &theta, &mut grad, &mut curv);
        if alpha == 0.0 {
            // Σg = 0 exactly in theory; remove round-off so that `H d = −g` stays consistent.
            centre(&mut grad);
        }
        if at_noise_floor(&grad, &weight_scale, &theta, alpha) {
            return Ok(finish(
                theta,
                iterations,
                Termination::Converged,
                last_delta,
            ));
        }
        let slope = newton_direction(&mut cg, agg, alpha, &curv, &grad, &mut dir);
        if slope.is_nan() || slope >= 0.0 {
            // No descent direction left at working precision: θ is a minimiser.
            return Ok(finish(
                theta,
                iterations,
                Termination::Converged,
                last_delta,
            ));
        }
        let accepted = line_search(agg, alpha, &theta, &dir, f, slope, &mut trial);
        iterations += 1;
        let Some((t, f_new)) = accepted else {
            // F cannot be decreased along a descent direction at working precision.
            if theta.iter().any(|x| !x.is_finite()) {
                return Err(FitError::NonFinite {
                    method: Method::Map,
                    iteration: iterations,
                });
            }
            return Ok(finish(
                theta,
                iterations,
                Termination::Converged,
                last_delta,
            ));
        };
        let delta = t * dir.iter().map(|x| x.abs()).sum::<f64>() / n as f64;
        std::mem::swap(&mut theta, &mut trial);
        f = f_new;
        last_delta = delta;
        if delta <= params.tol {
            return Ok(finish(theta, iterations, Termination::Converged, delta));
        }
        if iterations >= params.max_iter {
            return Ok(finish(theta, iterations, Termination::MaxIterations, delta));
        }
    }
}
