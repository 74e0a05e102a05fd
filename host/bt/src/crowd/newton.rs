//! Projected Newton on `(θ, η)` jointly for the Crowd-BT MAP (module docs of [`super`]), from
//! each starting point, with an EM cycle wherever it declines a step.
//!
//! Minimises `F(θ, η) = −log posterior = α·Σθ² − Σ_c w_c ln u_c − Σ_k ln Beta(η_k; a, b)`,
//! `u_c = η σ(d) + (1 − η) σ(−d)`, `d = θ_winner − θ_loser`, over `η ∈ [0, 1]^K`. With
//! `s = 2η − 1`, `σ' = σ(d)σ(−d)`, `σ'' = σ'(σ(−d) − σ(d))`, per comparison:
//! - `∂F/∂d = −w s σ'/u`, `∂F/∂η = −w (σ(d) − σ(−d))/u`;
//! - `∂²F/∂d² = w ((s σ'/u)² − s σ''/u)` (the pair curvature `c_ij` of `A`, the Bradley–Terry
//!   Hessian's shape: `A = 2αI + Σ c_ij (e_i − e_j)(e_i − e_j)ᵀ`),
//!   `∂²F/∂η² = w (σ(d) − σ(−d))²/u²` (the diagonal `D`), and `∂²F/∂d∂η = −w σ'/u²` (the
//!   border `B`, `n × K`, one entry per item and annotator that meet).
//!
//! The Newton system `[A B; Bᵀ D] Δ = −g` is solved by conjugate gradients (`Hv` is one sweep
//! over the pairs plus one over the border), preconditioned by `[diag A, B; Bᵀ, D]`, which is
//! inverted exactly through its Schur complement `S = D − Bᵀ diag(A)⁻¹ B`, a dense `K × K`
//! Cholesky factor: the border couples every η with hundreds of θ's, which diagonal scaling alone
//! would leave to CG. The bounds are handled as in Bertsekas (1982, "Projected Newton methods for
//! optimization problems with simple constraints"): an `η` within `ε` of a bound with the gradient
//! pushing it out is set on the bound and left out of the system (`ε = min(10⁻³, ‖x − P[x − ∇F]‖∞)`),
//! the others take the Newton step, projected into `[0, 1]`, with an Armijo search along the
//! projected path. Such boundary modes are common (`Beta(2, 1)` has its mode at `η = 1`, and a
//! truthful annotator's MAP is often there), and EM approaches them sublinearly.
//!
//! `F` is not convex (a mixture). A step is only taken when CG meets no negative curvature at its
//! first iteration, the direction descends and the line search succeeds; otherwise the caller
//! falls back to EM, which never lowers the posterior, and tries Newton again after it.

use nalgebra::{DMatrix, DVector};

use super::{Em, Problem, ReliabilityPrior};
use crate::Comparison;
use crate::map::hess_vec;

/// Largest number of free reliabilities for which the preconditioner factors the dense Schur
/// complement; above it, `D`'s diagonal alone.
const DENSE_BORDER: usize = 512;
/// Largest `ε` of the active set.
const ACTIVE_EPS: f64 = 1e-3;

/// One comparison as [`Local::evaluate`] reads it: the sweep runs over these in pair order, so
/// that the pair curvatures are written in sequence (in input order they are scattered over the
/// pairs and the sweep waits on memory).
struct Term {
    winner: usize,
    loser: usize,
    who: usize,
    pair: usize,
    /// The border entries of (winner, who) and (loser, who).
    at_winner: usize,
    at_loser: usize,
    weight: f64,
}

/// Where the border `B` has entries: one per (item, annotator) that meet in a comparison,
/// grouped by item; and the comparisons as [`Term`]s.
pub(super) struct Border {
    /// Entries of item `i`: `start[i]..start[i + 1]`.
    start: Vec<usize>,
    /// The annotator of each entry.
    annotator: Vec<usize>,
    terms: Vec<Term>,
}

impl Border {
    /// `pair_of[c]`: the pair of comparison `c` in the problem's aggregate.
    pub(super) fn new(
        n_items: usize,
        comparisons: &[Comparison],
        annotators: &[usize],
        pair_of: impl Fn(usize) -> usize,
    ) -> Self {
        let mut keys: Vec<(usize, usize)> = comparisons
            .iter()
            .zip(annotators)
            .flat_map(|(c, &k)| [(c.winner, k), (c.loser, k)])
            .collect();
        keys.sort_unstable();
        keys.dedup();
        let mut start = vec![0; n_items + 1];
        for &(i, _) in &keys {
            start[i + 1] += 1;
        }
        for i in 0..n_items {
            start[i + 1] += start[i];
        }
        // Every key was inserted above: the search always finds it.
        let entry = |key: (usize, usize)| keys.binary_search(&key).unwrap_or(0);
        let mut terms: Vec<Term> = comparisons
            .iter()
            .zip(annotators)
            .enumerate()
            .map(|(c, (cmp, &who))| Term {
                winner: cmp.winner,
                loser: cmp.loser,
                who,
                pair: pair_of(c),
                at_winner: entry((cmp.winner, who)),
                at_loser: entry((cmp.loser, who)),
                weight: cmp.weight,
            })
            .collect();
        terms.sort_by_key(|t| t.pair);
        Self {
            start,
            annotator: keys.into_iter().map(|(_, k)| k).collect(),
            terms,
        }
    }

    /// `out_θ += B v_η` and `out_η += Bᵀ v_θ` for the border values `b`.
    fn apply(&self, b: &[f64], v: &[f64], out: &mut [f64]) {
        let n = self.start.len() - 1;
        for (i, run) in self.start.windows(2).enumerate() {
            let mut acc = 0.0;
            for (&value, &k) in b[run[0]..run[1]]
                .iter()
                .zip(&self.annotator[run[0]..run[1]])
            {
                acc += value * v[n + k];
                out[n + k] += value * v[i];
            }
            out[i] += acc;
        }
    }
}

/// `F`, its gradient and its Hessian's parts at one point `x = (θ, η)`.
struct Local {
    x: Vec<f64>,
    f: f64,
    grad: Vec<f64>,
    /// `A`'s pair curvatures, in `problem.agg.pairs` order.
    curv: Vec<f64>,
    /// `B`'s values, by [`Border`] entry.
    border: Vec<f64>,
    /// `D`.
    diag_eta: Vec<f64>,
}

impl Local {
    fn new(problem: &Problem<'_>) -> Self {
        let m = problem.agg.n_items + problem.n_annotators;
        Self {
            x: vec![0.0; m],
            f: 0.0,
            grad: vec![0.0; m],
            curv: vec![0.0; problem.agg.pairs.len()],
            border: vec![0.0; problem.border.annotator.len()],
            diag_eta: vec![0.0; problem.n_annotators],
        }
    }

    /// Evaluates everything at `self.x` in one sweep over the comparisons.
    fn evaluate(&mut self, problem: &Problem<'_>, alpha: f64, prior: &ReliabilityPrior) {
        let n_items = problem.agg.n_items;
        self.grad.fill(0.0);
        self.curv.fill(0.0);
        self.border.fill(0.0);
        self.diag_eta.fill(0.0);
        let (theta, eta) = self.x.split_at(n_items);
        let (g_theta, g_eta) = self.grad.split_at_mut(n_items);
        let mut log_lik = 0.0;
        for t in &problem.border.terms {
            let rel = eta[t.who];
            let diff = theta[t.winner] - theta[t.loser];
            // σ(d) and σ(−d) from one exp.
            let tail = (-diff.abs()).exp();
            let (hi, lo) = (1.0 / (1.0 + tail), tail / (1.0 + tail));
            let (fwd, rev) = if diff >= 0.0 { (hi, lo) } else { (lo, hi) };
            let total = rel * fwd + (1.0 - rel) * rev;
            log_lik += t.weight * total.max(f64::MIN_POSITIVE).ln();
            if total <= 0.0 {
                continue;
            }
            let inv = total.recip();
            let (slope, dq, spread) = (2.0 * rel - 1.0, fwd * rev, fwd - rev);
            let g_diff = t.weight * slope * dq * inv;
            g_theta[t.winner] -= g_diff;
            g_theta[t.loser] += g_diff;
            g_eta[t.who] -= t.weight * spread * inv;
            self.curv[t.pair] += t.weight * slope * dq * inv * (slope * dq * inv + spread);
            let cross = t.weight * dq * inv * inv;
            self.border[t.at_winner] -= cross;
            self.border[t.at_loser] += cross;
            self.diag_eta[t.who] += t.weight * (spread * inv).powi(2);
        }
        add_prior(prior, eta, g_eta, &mut self.diag_eta);
        for (g, &t) in g_theta.iter_mut().zip(theta) {
            *g += 2.0 * alpha * t;
        }
        self.f = alpha * theta.iter().map(|t| t * t).sum::<f64>()
            - log_lik
            - eta.iter().map(|&e| prior.log_density(e)).sum::<f64>();
    }
}

/// The reliability prior's gradient and curvature in `F` (a zero exponent adds nothing).
fn add_prior(prior: &ReliabilityPrior, eta: &[f64], grad: &mut [f64], curv: &mut [f64]) {
    let (am, bm) = (prior.a - 1.0, prior.b - 1.0);
    for ((g, h), &e) in grad.iter_mut().zip(curv).zip(eta) {
        if am > 0.0 {
            *g -= am / e;
            *h += am / (e * e);
        }
        if bm > 0.0 {
            *g += bm / (1.0 - e);
            *h += bm / ((1.0 - e) * (1.0 - e));
        }
    }
}

/// What one reliability does in a Newton step.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    /// Takes the Newton step.
    Free,
    /// Set on this bound and left out of the system.
    Bound(f64),
    /// Left where it is (no curvature: an annotator without answers under a flat prior).
    Fixed,
}

/// The ε-active set (module docs).
fn roles(at: &Local, n: usize) -> Vec<Role> {
    let (eta, g) = (&at.x[n..], &at.grad[n..]);
    let projected = at.grad[..n]
        .iter()
        .map(|g| g.abs())
        .chain(
            eta.iter()
                .zip(g)
                .map(|(&e, &gk)| (e - (e - gk).clamp(0.0, 1.0)).abs()),
        )
        .fold(0.0, f64::max);
    let eps = ACTIVE_EPS.min(projected);
    eta.iter()
        .zip(g)
        .zip(&at.diag_eta)
        .map(|((&e, &gk), &h)| {
            if e >= 1.0 - eps && gk < 0.0 {
                Role::Bound(1.0)
            } else if e <= eps && gk > 0.0 {
                Role::Bound(0.0)
            } else if h > 0.0 && h.is_finite() {
                Role::Free
            } else {
                Role::Fixed
            }
        })
        .collect()
}

/// `M⁻¹` of the bordered preconditioner `[diag A, B; Bᵀ, D]` on the free variables.
struct Preconditioner {
    inv_diag: Vec<f64>,
    /// The free reliabilities and the Cholesky factor of their Schur complement (`None`: `D`'s
    /// diagonal is used).
    free: Vec<usize>,
    schur: Option<nalgebra::Cholesky<f64, nalgebra::Dyn>>,
    /// Scratch vectors of [`Preconditioner::apply`].
    work: [Vec<f64>; 2],
}

impl Preconditioner {
    /// `None` when `diag A` is not positive: `H` is then not positive definite.
    fn new(problem: &Problem<'_>, alpha: f64, at: &Local, roles: &[Role]) -> Option<Self> {
        let n = problem.agg.n_items;
        let mut diag = vec![2.0 * alpha; n];
        for (p, &c) in problem.agg.pairs.iter().zip(&at.curv) {
            diag[p.i] += c;
            diag[p.j] += c;
        }
        if diag.iter().any(|&x| !(x > 0.0 && x.is_finite())) {
            return None;
        }
        let inv_diag: Vec<f64> = diag.iter().map(|x| x.recip()).collect();
        let free: Vec<usize> = (0..roles.len())
            .filter(|&k| roles[k] == Role::Free)
            .collect();
        let schur = (free.len() <= DENSE_BORDER)
            .then(|| schur(problem, at, &inv_diag, &free).cholesky())
            .flatten();
        let m = at.x.len();
        Some(Self {
            inv_diag,
            free,
            schur,
            work: [vec![0.0; m], vec![0.0; m]],
        })
    }

    /// `z = M⁻¹ r` (`z`'s non-free reliabilities are 0).
    fn apply(&mut self, problem: &Problem<'_>, at: &Local, r: &[f64], z: &mut [f64]) {
        let n = self.inv_diag.len();
        z.fill(0.0);
        let Some(chol) = &self.schur else {
            for (zi, (ri, d)) in z.iter_mut().zip(r.iter().zip(&self.inv_diag)) {
                *zi = ri * d;
            }
            for &k in &self.free {
                z[n + k] = r[n + k] / at.diag_eta[k];
            }
            return;
        };
        // z_η = S⁻¹ (r_η − Bᵀ diag(A)⁻¹ r_θ), z_θ = diag(A)⁻¹ (r_θ − B z_η).
        let [t, product] = &mut self.work;
        t.fill(0.0);
        product.fill(0.0);
        for ((ti, ri), d) in t.iter_mut().zip(&r[..n]).zip(&self.inv_diag) {
            *ti = ri * d;
        }
        problem.border.apply(&at.border, t, product);
        let rhs = DVector::from_iterator(
            self.free.len(),
            self.free.iter().map(|&k| r[n + k] - product[n + k]),
        );
        let z_eta = chol.solve(&rhs);
        t.fill(0.0);
        for (&k, &v) in self.free.iter().zip(z_eta.iter()) {
            t[n + k] = v;
            z[n + k] = v;
        }
        product.fill(0.0);
        problem.border.apply(&at.border, t, product);
        for (i, zi) in z[..n].iter_mut().enumerate() {
            *zi = (r[i] - product[i]) * self.inv_diag[i];
        }
    }
}

/// `S = D − Bᵀ diag(A)⁻¹ B` on the free reliabilities (item by item, `O(Σ_i entries_i²)`).
fn schur(problem: &Problem<'_>, at: &Local, inv_diag: &[f64], free: &[usize]) -> DMatrix<f64> {
    let border = &problem.border;
    let mut index = vec![usize::MAX; problem.n_annotators];
    for (f, &k) in free.iter().enumerate() {
        index[k] = f;
    }
    let mut s = DMatrix::from_fn(free.len(), free.len(), |a, b| {
        if a == b { at.diag_eta[free[a]] } else { 0.0 }
    });
    for (i, &inv) in inv_diag.iter().enumerate() {
        let entries = border.start[i]..border.start[i + 1];
        for e in entries.clone() {
            let a = index[border.annotator[e]];
            if a == usize::MAX {
                continue;
            }
            for e2 in entries.clone() {
                let b = index[border.annotator[e2]];
                if b != usize::MAX {
                    s[(a, b)] -= at.border[e] * at.border[e2] * inv;
                }
            }
        }
    }
    s
}

/// Outcome of [`Newton::step`].
pub(super) enum Step {
    /// A step was taken: the larger of the mean absolute changes of `θ` and of `η`.
    Moved(f64),
    /// No Newton step from here (not positive definite, no descent, or no decrease).
    Declined,
}

/// Workspace of the joint Newton iteration.
pub(super) struct Newton {
    at: Local,
    trial: Local,
    dir: Vec<f64>,
    /// CG's residual, preconditioned residual, search direction and `H p`.
    cg: [Vec<f64>; 4],
    /// Norm of the (free) gradient at the first step, for the forcing term.
    g0: Option<f64>,
}

impl Newton {
    pub(super) fn new(problem: &Problem<'_>) -> Self {
        let m = problem.agg.n_items + problem.n_annotators;
        Self {
            at: Local::new(problem),
            trial: Local::new(problem),
            dir: vec![0.0; m],
            cg: std::array::from_fn(|_| vec![0.0; m]),
            g0: None,
        }
    }

    /// One projected Newton step from `em`'s `(θ, η)`, which it moves on success.
    pub(super) fn step(
        &mut self,
        problem: &Problem<'_>,
        alpha: f64,
        prior: &ReliabilityPrior,
        em: &mut Em,
    ) -> Step {
        let n = problem.agg.n_items;
        let (theta, eta) = self.trial.x.split_at(n);
        if theta == em.theta.as_slice() && eta == em.eta.as_slice() {
            // The last accepted trial, evaluated already.
            std::mem::swap(&mut self.at, &mut self.trial);
        } else {
            self.at.x[..n].copy_from_slice(&em.theta);
            self.at.x[n..].copy_from_slice(&em.eta);
            self.at.evaluate(problem, alpha, prior);
        }
        let roles = roles(&self.at, n);
        let Some(mut pre) = Preconditioner::new(problem, alpha, &self.at, &roles) else {
            return Step::Declined;
        };
        if !(self.at.f.is_finite() && self.solve(problem, alpha, &mut pre, &roles)) {
            return Step::Declined;
        }
        let slope: f64 = self.at.grad.iter().zip(&self.dir).map(|(g, d)| g * d).sum();
        if slope.is_nan() || slope >= 0.0 || !self.line_search(problem, alpha, prior, &roles) {
            return Step::Declined;
        }
        let (theta, eta) = self.trial.x.split_at(n);
        let change = crate::data::mean_abs_diff(theta, &em.theta)
            .max(crate::data::mean_abs_diff(eta, &em.eta));
        em.theta.copy_from_slice(theta);
        em.eta.copy_from_slice(eta);
        Step::Moved(change)
    }

    /// `out = H v` on the free variables (`v`'s others are 0).
    fn hess(&self, problem: &Problem<'_>, alpha: f64, roles: &[Role], v: &[f64], out: &mut [f64]) {
        let n = problem.agg.n_items;
        hess_vec(&problem.agg, alpha, &self.at.curv, &v[..n], &mut out[..n]);
        for ((o, x), h) in out[n..].iter_mut().zip(&v[n..]).zip(&self.at.diag_eta) {
            *o = x * h;
        }
        problem.border.apply(&self.at.border, v, out);
        for (o, role) in out[n..].iter_mut().zip(roles) {
            if *role != Role::Free {
                *o = 0.0;
            }
        }
    }

    /// Preconditioned CG for `H dir = −g` on the free variables, to the relative residual
    /// `min(0.5, √(‖g‖/‖g₀‖))` (as `map.rs`). `false` when `H` shows negative curvature before
    /// any progress (or there is nothing to solve).
    fn solve(
        &mut self,
        problem: &Problem<'_>,
        alpha: f64,
        pre: &mut Preconditioner,
        roles: &[Role],
    ) -> bool {
        let n = problem.agg.n_items;
        let [mut r, mut z, mut p, mut hp] = std::mem::take(&mut self.cg);
        for (i, (ri, g)) in r.iter_mut().zip(&self.at.grad).enumerate() {
            *ri = if i < n || roles[i - n] == Role::Free {
                -g
            } else {
                0.0
            };
        }
        let r0 = dot(&r, &r).sqrt();
        let g0 = *self.g0.get_or_insert(r0);
        let forcing = (r0 / g0).min(0.1);
        self.dir.fill(0.0);
        let mut ok = r0 > 0.0;
        if ok {
            pre.apply(problem, &self.at, &r, &mut z);
            p.copy_from_slice(&z);
            let mut rz = dot(&r, &z);
            for it in 0..2 * r.len() + 10 {
                self.hess(problem, alpha, roles, &p, &mut hp);
                let php = dot(&p, &hp);
                if php.is_nan() || php <= 0.0 {
                    ok = it > 0;
                    break;
                }
                let step = rz / php;
                for ((d, pi), (ri, hpi)) in self.dir.iter_mut().zip(&p).zip(r.iter_mut().zip(&hp)) {
                    *d += step * pi;
                    *ri -= step * hpi;
                }
                if dot(&r, &r).sqrt() <= forcing * r0 {
                    break;
                }
                pre.apply(problem, &self.at, &r, &mut z);
                let rz_new = dot(&r, &z);
                let beta = rz_new / rz;
                rz = rz_new;
                for (pi, zi) in p.iter_mut().zip(&z) {
                    *pi = zi + beta * *pi;
                }
            }
        }
        self.cg = [r, z, p, hp];
        ok
    }

    /// Armijo search along the projected path `x(t) = P[x + t·dir]` (bound reliabilities on
    /// their bound); leaves the accepted point in `self.trial`.
    fn line_search(
        &mut self,
        problem: &Problem<'_>,
        alpha: f64,
        prior: &ReliabilityPrior,
        roles: &[Role],
    ) -> bool {
        let n = problem.agg.n_items;
        let (at, trial) = (&self.at, &mut self.trial);
        // Round-off in F near the optimum.
        let slack = 1e-13 * (1.0 + at.f.abs());
        let mut t = 1.0;
        for _ in 0..60 {
            for (i, (x, (a, d))) in trial
                .x
                .iter_mut()
                .zip(at.x.iter().zip(&self.dir))
                .enumerate()
            {
                *x = if i < n {
                    a + t * d
                } else {
                    match roles[i - n] {
                        Role::Free => (a + t * d).clamp(0.0, 1.0),
                        Role::Bound(b) => b,
                        Role::Fixed => *a,
                    }
                };
            }
            trial.evaluate(problem, alpha, prior);
            let decrease: f64 = at
                .grad
                .iter()
                .zip(trial.x.iter().zip(&at.x))
                .map(|(g, (x, a))| g * (x - a))
                .sum();
            if trial.f.is_finite() && trial.f <= at.f + 1e-4 * decrease.min(0.0) + slack {
                return true;
            }
            t *= 0.5;
        }
        false
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
