//! The Laplace posterior `N(θ̂, Σ)` of a fit (see [`crate::summarize`]), computed without ever
//! inverting the information matrix `H` densely.
//!
//! Dense path (`n ≤ dense_limit`): one blocked Cholesky `H = L Lᵀ` and one blocked triangular
//! inverse `W = L⁻¹`, both with their `O(n³)` work in `matrixmultiply`'s GEMM (nalgebra's own
//! `cholesky().inverse()` runs column by column at a tenth of that speed; nalgebra has no blocked
//! factorisation, hence the hand-written blocking). Then `K = H⁻¹ = WᵀW`: `K_ii = ‖W e_i‖²`,
//! `K_ij = (W e_i)·(W e_j)`, and the centring of `Σ = P K P` needs only `K 1 = Wᵀ(W 1)`.
//! Covariances of score differences `θ_a − θ_b` are the same under `K` and `Σ` (`P` only adds
//! multiples of `1`), so P(best) reads them from `W` directly.
//!
//! Sparse path (`n > dense_limit`): no standard errors; the covariance of the differences
//! `θ_c − θ_top` needed by P(best) and the margin comes from conjugate-gradient solves
//! `H x = e_c − e_top` with `H v` computed over the compared pairs (`O(#pairs)` memory).

use nalgebra::{DMatrix, DMatrixViewMut, DVector};

use super::data::{Aggregated, scatter_pairs, sigmoid};
use super::par::both;
use super::{Fit, Method};

/// Block size of the dense factorisations (GEMM panels).
const BLOCK: usize = 96;
/// From this many candidates on, their covariance is computed on two threads.
const PARALLEL_COLUMNS: usize = 64;
/// Relative residual at which the sparse path's CG solves stop.
const CG_TOL: f64 = 1e-10;

/// The prior's curvature on the diagonal of `H` and the likelihood curvature `c_ij` per pair.
pub(crate) struct Information<'a> {
    agg: &'a Aggregated,
    /// `c_ij = (w_ij + w_ji) p (1 − p)`, in `agg.pairs` order.
    curv: Vec<f64>,
    /// Prior part of `diag(H)`: `2α` (map), `α n w_i / Σw` (mm), 0 (α = 0).
    prior: Vec<f64>,
    /// α = 0: `H` is singular along `1`; use `H + 11ᵀ/n`, whose inverse minus `11ᵀ/n` is `H⁺`.
    rank_one: bool,
}

impl<'a> Information<'a> {
    /// The observed information of `fit`'s objective at its scores (module docs of `summary`).
    pub(crate) fn new(agg: &'a Aggregated, fit: &Fit) -> Self {
        let theta = &fit.scores;
        let curv = agg
            .pairs
            .iter()
            .map(|p| {
                let prob = sigmoid(theta[p.i] - theta[p.j]);
                (p.wij + p.wji) * prob * (1.0 - prob)
            })
            .collect();
        Self::with_curvature(agg, fit, curv)
    }

    /// The information of `fit`'s prior plus a likelihood whose curvature in `θ_i − θ_j` is
    /// `curv` per pair (in `agg.pairs` order).
    pub(crate) fn with_curvature(agg: &'a Aggregated, fit: &Fit, curv: Vec<f64>) -> Self {
        let n = agg.n_items;
        let theta = &fit.scores;
        let alpha = fit.alpha;
        let prior = if alpha <= 0.0 {
            vec![0.0; n]
        } else if fit.method == Method::Map {
            vec![2.0 * alpha; n]
        } else {
            let max = theta.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let e: Vec<f64> = theta.iter().map(|t| (t - max).exp()).collect();
            let sum: f64 = e.iter().sum();
            e.iter().map(|ei| alpha * n as f64 * ei / sum).collect()
        };
        Self {
            agg,
            curv,
            prior,
            rank_one: alpha <= 0.0,
        }
    }

    /// Number of items.
    pub(crate) fn n_items(&self) -> usize {
        self.agg.n_items
    }

    /// The lower triangle of dense `H` (plus `11ᵀ/n` when α = 0), all the factorisation reads;
    /// the upper one is left out (its writes would stride through memory: pairs come sorted by
    /// `(i, j)`, `i < j`, so the lower entries `(j, i)` of one `i` are adjacent).
    fn dense_lower(&self) -> DMatrix<f64> {
        let n = self.agg.n_items;
        let mut h = DMatrix::<f64>::from_diagonal(&DVector::from_column_slice(&self.prior));
        for (p, &c) in self.agg.pairs.iter().zip(&self.curv) {
            h[(p.i, p.i)] += c;
            h[(p.j, p.j)] += c;
            h[(p.j, p.i)] -= c;
        }
        if self.rank_one {
            h.add_scalar_mut(1.0 / n as f64);
        }
        h
    }

    /// `diag(H)` (plus `1/n` when α = 0).
    fn diagonal(&self) -> Vec<f64> {
        let n = self.agg.n_items;
        let mut d = self.prior.clone();
        for (p, &c) in self.agg.pairs.iter().zip(&self.curv) {
            d[p.i] += c;
            d[p.j] += c;
        }
        if self.rank_one {
            for x in &mut d {
                *x += 1.0 / n as f64;
            }
        }
        d
    }

    /// `out = H v` (plus `11ᵀv/n` when α = 0), one sweep over the pairs.
    fn apply(&self, v: &[f64], out: &mut [f64]) {
        for ((o, &x), &d) in out.iter_mut().zip(v).zip(&self.prior) {
            *o = d * x;
        }
        scatter_pairs(&self.agg.pairs, out, |k, p| {
            self.curv[k] * (v[p.i] - v[p.j])
        });
        if self.rank_one {
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            for o in out.iter_mut() {
                *o += mean;
            }
        }
    }
}

/// Overwrites the SPD matrix `mat` with its lower Cholesky factor (upper triangle zeroed),
/// blocked so that the trailing updates are GEMMs; `None` if `mat` is not positive definite.
fn cholesky_blocked(mat: &mut DMatrix<f64>) -> Option<()> {
    let size = mat.nrows();
    // Panel buffers shared by all block columns: fresh pages are slow to touch.
    let mut panel_buf = vec![0.0; size * BLOCK.min(size)];
    let mut panel_t_buf = vec![0.0; size * BLOCK.min(size)];
    let mut col = 0;
    while col < size {
        let width = BLOCK.min(size - col);
        let l11 = mat
            .view((col, col), (width, width))
            .clone_owned()
            .cholesky()?
            .unpack();
        mat.view_mut((col, col), (width, width)).copy_from(&l11);
        let below = col + width;
        let rest = size - below;
        if rest > 0 {
            // Panel: L21 = A21 L11⁻ᵀ.
            let inv_t = inverse_lower(&l11)?.transpose();
            let mut panel = DMatrixViewMut::from_slice(&mut panel_buf[..rest * width], rest, width);
            panel.gemm(1.0, &mat.view((below, col), (rest, width)), &inv_t, 0.0);
            mat.view_mut((below, col), (rest, width)).copy_from(&panel);
            let mut panel_t =
                DMatrixViewMut::from_slice(&mut panel_t_buf[..rest * width], width, rest);
            panel.transpose_to(&mut panel_t);
            trailing_update(mat, below, &panel, &panel_t);
        }
        col = below;
    }
    mat.fill_upper_triangle(0.0, 1);
    Some(())
}

/// `A22 −= L21 L21ᵀ` on the lower block columns of `mat` from `below` on (`L21` is `panel`).
fn trailing_update(
    mat: &mut DMatrix<f64>,
    below: usize,
    panel: &DMatrixViewMut<'_, f64>,
    panel_t: &DMatrixViewMut<'_, f64>,
) {
    let rest = mat.nrows() - below;
    let width = panel.ncols();
    let mut off = 0;
    while off < rest {
        let cols = BLOCK.min(rest - off);
        mat.view_mut((below + off, below + off), (rest - off, cols))
            .gemm(
                -1.0,
                &panel.view((off, 0), (rest - off, width)),
                &panel_t.view((0, off), (width, cols)),
                1.0,
            );
        off += cols;
    }
}

/// Inverse of a small lower-triangular block (unblocked).
fn inverse_lower(l: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    l.solve_lower_triangular(&DMatrix::identity(l.nrows(), l.nrows()))
}

/// Overwrites the lower-triangular `m` (non-zero diagonal) with `W = L⁻¹`, by block rows:
/// `W_ij = −W_ii Σ_{j ≤ k < i} L_ik W_kj`, each sum one GEMM. In place because, going through
/// row `i` left to right, `W_ij` only replaces an `L_ij` no later block of the row reads.
fn invert_lower_blocked(m: &mut DMatrix<f64>) -> Option<()> {
    let n = m.nrows();
    let starts: Vec<usize> = (0..n).step_by(BLOCK).collect();
    let mut t_buf = vec![0.0; BLOCK * BLOCK];
    for (bi, &i0) in starts.iter().enumerate() {
        let ib = BLOCK.min(n - i0);
        let w_ii = inverse_lower(&m.view((i0, i0), (ib, ib)).clone_owned())?;
        for &j0 in &starts[..bi] {
            let jb = BLOCK.min(n - j0);
            let mut t = DMatrixViewMut::from_slice(&mut t_buf[..ib * jb], ib, jb);
            t.gemm(
                1.0,
                &m.view((i0, j0), (ib, i0 - j0)),
                &m.view((j0, j0), (i0 - j0, jb)),
                0.0,
            );
            m.view_mut((i0, j0), (ib, jb)).gemm(-1.0, &w_ii, &t, 0.0);
        }
        m.view_mut((i0, i0), (ib, ib)).copy_from(&w_ii);
    }
    Some(())
}

/// Dense posterior: `W = L⁻¹`, `K_ii`, and the centring terms of `Σ = P WᵀW P`.
pub(crate) struct Dense {
    w: DMatrix<f64>,
    /// `K_ii = ‖W e_i‖²` (column `i` of `W` is zero above row `i`).
    k_diag: Vec<f64>,
    /// `(K 1)_i / n`.
    row_mean: Vec<f64>,
    /// `1ᵀ K 1 / n²`.
    total_mean: f64,
}

impl Dense {
    /// Factorises `info`; `None` if `H` is not positive definite.
    pub(crate) fn new(info: &Information<'_>) -> Option<Self> {
        let mut w = info.dense_lower();
        cholesky_blocked(&mut w)?;
        invert_lower_blocked(&mut w)?;
        let n = w.nrows();
        let k_diag = (0..n)
            .map(|i| w.view((i, i), (n - i, 1)).norm_squared())
            .collect();
        let k1 = w.tr_mul(&(&w * DVector::from_element(n, 1.0)));
        let row_mean: Vec<f64> = k1.iter().map(|x| x / n as f64).collect();
        let total_mean = row_mean.iter().sum::<f64>() / n as f64;
        Some(Self {
            w,
            k_diag,
            row_mean,
            total_mean,
        })
    }

    /// `Σ_ii`, the centred variance of item `i`'s score.
    pub(crate) fn variance(&self, i: usize) -> f64 {
        self.k_diag[i] - 2.0 * self.row_mean[i] + self.total_mean
    }

    /// `var(θ_i − θ_top)` for every item `i` (0 for `top`).
    pub(crate) fn diff_variances(&self, top: usize) -> Vec<f64> {
        let k_t = self.w.tr_mul(&self.w.column(top));
        let k_tt = self.k_diag[top];
        (0..self.w.ncols())
            .map(|i| self.k_diag[i] + k_tt - 2.0 * k_t[i])
            .collect()
    }

    /// `var(θ_i − θ_top)` for one item.
    pub(crate) fn diff_variance(&self, i: usize, top: usize) -> f64 {
        let k_it = self.w.column(i).dot(&self.w.column(top));
        self.k_diag[i] + self.k_diag[top] - 2.0 * k_it
    }

    /// Covariance matrix of `θ_c − θ_top` over `cands`: `GᵀG` with `G = W[:, c] − W[:, top]`.
    pub(crate) fn diff_covariance(&self, cands: &[usize], top: usize) -> DMatrix<f64> {
        let n = self.w.nrows();
        let wt = self.w.column(top);
        let mut g = DMatrix::<f64>::zeros(n, cands.len());
        for (a, &c) in cands.iter().enumerate() {
            let mut col = g.column_mut(a);
            col.copy_from(&self.w.column(c));
            col -= &wt;
        }
        let g_t = g.transpose();
        // One GEMM per half of the columns, on two threads (`tr_mul` is a loop of dot products).
        let k = cands.len();
        let mut cov = DMatrix::<f64>::zeros(k, k);
        let half = k / 2;
        let (left, right) = cov.as_mut_slice().split_at_mut(half * k);
        let product = |out: &mut [f64], cols: std::ops::Range<usize>| {
            let mut out = DMatrixViewMut::from_slice(out, k, cols.len());
            out.gemm(1.0, &g_t, &g.columns(cols.start, cols.len()), 0.0);
        };
        both(
            k >= PARALLEL_COLUMNS,
            || product(left, 0..half),
            || product(right, half..k),
        );
        cov
    }
}

/// Sparse posterior: `H` applied over the pairs, CG solves for the columns P(best) needs.
pub(crate) struct Sparse<'a> {
    info: Information<'a>,
    diag: Vec<f64>,
}

impl<'a> Sparse<'a> {
    /// Wraps `info` (nothing is factorised).
    pub(crate) fn new(info: Information<'a>) -> Self {
        let diag = info
            .diagonal()
            .into_iter()
            .map(|d| if d > 0.0 { d } else { 1.0 })
            .collect();
        Self { info, diag }
    }

    /// Solves `H x = b` by Jacobi-preconditioned CG to relative residual [`CG_TOL`].
    fn solve(&self, rhs: &[f64]) -> Option<Vec<f64>> {
        let len = rhs.len();
        let mut sol = vec![0.0; len];
        let mut res = rhs.to_vec();
        let res0 = dot(&res, &res).sqrt();
        if res0 == 0.0 {
            return Some(sol);
        }
        let mut pre: Vec<f64> = res.iter().zip(&self.diag).map(|(r, d)| r / d).collect();
        let mut dir = pre.clone();
        let mut h_dir = vec![0.0; len];
        let mut rz = dot(&res, &pre);
        for _ in 0..(10 * len + 100) {
            self.info.apply(&dir, &mut h_dir);
            let curvature = dot(&dir, &h_dir);
            if curvature.is_nan() || curvature <= 0.0 {
                return None;
            }
            let step = rz / curvature;
            for (s, p) in sol.iter_mut().zip(&dir) {
                *s += step * p;
            }
            for (r, h) in res.iter_mut().zip(&h_dir) {
                *r -= step * h;
            }
            if dot(&res, &res).sqrt() <= CG_TOL * res0 {
                return Some(sol);
            }
            for ((z, r), d) in pre.iter_mut().zip(&res).zip(&self.diag) {
                *z = r / d;
            }
            let rz_new = dot(&res, &pre);
            let beta = rz_new / rz;
            rz = rz_new;
            for (p, z) in dir.iter_mut().zip(&pre) {
                *p = z + beta * *p;
            }
        }
        Some(sol)
    }

    /// Upper bounds of `var(θ_i − θ_top)` for screening: exact `K e_top` from one solve, and
    /// `K_ii ≤ 1/λ_min(H) ≤ 1/min(prior)` (for α = 0, where the prior is 0, the conditional
    /// variance `1/H_ii` stands in: an estimate, not a bound).
    pub(crate) fn diff_variance_bounds(&self, top: usize) -> Option<Vec<f64>> {
        let n = self.diag.len();
        let mut e = vec![0.0; n];
        e[top] = 1.0;
        let k_t = self.solve(&e)?;
        let lambda = self
            .info
            .prior
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        Some(
            (0..n)
                .map(|i| {
                    let k_ii = if lambda > 0.0 {
                        1.0 / lambda
                    } else {
                        1.0 / self.diag[i]
                    };
                    k_ii + k_t[top] - 2.0 * k_t[i]
                })
                .collect(),
        )
    }

    /// Covariance matrix of `θ_c − θ_top` over `cands`: one CG solve per candidate, the
    /// independent solves shared over two threads.
    pub(crate) fn diff_covariance(&self, cands: &[usize], top: usize) -> Option<DMatrix<f64>> {
        let n = self.diag.len();
        let solve_all = |part: &[usize]| -> Option<Vec<Vec<f64>>> {
            part.iter()
                .map(|&c| {
                    let mut b = vec![0.0; n];
                    b[c] += 1.0;
                    b[top] -= 1.0;
                    self.solve(&b)
                })
                .collect()
        };
        let (first, second) = cands.split_at(cands.len() / 2);
        let (head, tail) = both(!first.is_empty(), || solve_all(first), || solve_all(second));
        let mut cols = head?;
        cols.extend(tail?);
        Some(DMatrix::from_fn(cands.len(), cands.len(), |a, b| {
            let (x, y) = (&cols[a], &cols[b]);
            0.5 * ((x[cands[b]] - x[top]) + (y[cands[a]] - y[top]))
        }))
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
