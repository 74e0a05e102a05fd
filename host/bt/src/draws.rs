//! Monte Carlo P(best) (module docs of `summary`): the fraction of draws `d = μ + L z`,
//! `z ~ N(0, I)`, in which every `d_a < 0`, i.e. no candidate's score beats the top item's.
//!
//! `d_a` needs only `z_0..=z_a` (`L` is lower triangular), so draws are checked one block of
//! [`CANDIDATE_BLOCK`] candidates at a time: the block's normals are drawn only for the draws
//! still alive, one GEMM gives their `d` for the block, and the draws it rules out are dropped.
//! Most draws end in the first block (the closest candidates come first); a draw that survives
//! them all costs about `n²/2` multiply-adds, which in GEMM (`matrixmultiply` through nalgebra,
//! with the CPU's widest vectors) run several times faster than as dot products in our build.
//! The draws are made and checked in `f32`, twice the lanes of `f64`: a draw whose sign
//! rounding could flip lies within about `1e-7` of the boundary, which for 10,000 draws changes
//! the count with probability about `1e-3` and then by one.
//!
//! Streams: the draws come in blocks of [`DRAW_BLOCK`]; block `b` reads `ChaCha8` stream `b` of
//! the seed (`rand_chacha` promises that stream across versions), so the count is the same
//! however the blocks are shared over threads.

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::par::both;

/// Draws per random stream.
const DRAW_BLOCK: usize = 1000;
/// Candidates checked per GEMM.
const CANDIDATE_BLOCK: usize = 32;
/// From this many candidates on, the blocks of draws are shared over two threads.
const PARALLEL_CANDIDATES: usize = 32;

/// The number of `draws` draws (seeded by `seed`) in which `μ + L z < 0` everywhere; `l` is the
/// lower Cholesky factor of the covariance of `d`.
pub(crate) fn count_best(mu: &[f64], l: &DMatrix<f64>, draws: usize, seed: u64) -> usize {
    #[allow(clippy::cast_possible_truncation)] // f32 on purpose (module docs)
    let (mu, l) = (
        mu.iter().map(|&m| m as f32).collect::<Vec<f32>>(),
        l.map(|x| x as f32),
    );
    let (mu, l) = (mu.as_slice(), &l);
    let blocks: Vec<(u64, usize)> = (0..draws.div_ceil(DRAW_BLOCK))
        .map(|b| (b as u64, DRAW_BLOCK.min(draws - b * DRAW_BLOCK)))
        .collect();
    let count = |part: &[(u64, usize)]| -> usize {
        let mut work = Work::new(mu.len(), part.iter().map(|b| b.1).max().unwrap_or(0));
        part.iter()
            .map(|&(b, k)| work.count(mu, l, seed, b, k))
            .sum()
    };
    let (first, second) = blocks.split_at(blocks.len() / 2);
    let parallel = mu.len() >= PARALLEL_CANDIDATES && !first.is_empty();
    let (a, b) = both(parallel, || count(first), || count(second));
    a + b
}

/// Buffers reused across blocks of draws (fresh pages are slow to touch).
struct Work {
    /// One column per draw, the live draws first.
    z: DMatrix<f32>,
    /// `L z` for one candidate block.
    d: DMatrix<f32>,
}

impl Work {
    fn new(candidates: usize, draws: usize) -> Self {
        Self {
            z: DMatrix::zeros(candidates, draws),
            d: DMatrix::zeros(CANDIDATE_BLOCK.min(candidates), draws),
        }
    }

    /// The draws of stream `block` (`draws` of them) in which the top item is best.
    fn count(
        &mut self,
        mu: &[f32],
        l: &DMatrix<f32>,
        seed: u64,
        block: u64,
        draws: usize,
    ) -> usize {
        let n = mu.len();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(block);
        let mut alive = draws;
        let mut a0 = 0;
        while a0 < n && alive > 0 {
            let width = CANDIDATE_BLOCK.min(n - a0);
            let a1 = a0 + width;
            for col in 0..alive {
                for a in a0..a1 {
                    self.z[(a, col)] = StandardNormal.sample(&mut rng);
                }
            }
            let mut d = self.d.view_mut((0, 0), (width, alive));
            d.gemm(
                1.0,
                &l.view((a0, 0), (width, a1)),
                &self.z.view((0, 0), (a1, alive)),
                0.0,
            );
            alive = self.keep_survivors(&mu[a0..a1], alive, a1);
            a0 = a1;
        }
        alive
    }

    /// Moves the draws whose `μ + d` is negative across the block to the front (their first
    /// `rows` normals, all that later blocks read); returns how many there are.
    fn keep_survivors(&mut self, mu: &[f32], alive: usize, rows: usize) -> usize {
        let n = self.z.nrows();
        let mut kept = 0;
        for col in 0..alive {
            let d = self.d.column(col);
            // `<` is false for NaN: a draw with a NaN difference does not count as best.
            if mu.iter().zip(d.iter()).all(|(m, x)| m + x < 0.0) {
                if kept != col {
                    self.z
                        .as_mut_slice()
                        .copy_within(col * n..col * n + rows, kept * n);
                }
                kept += 1;
            }
        }
        kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The count of the straightforward method, `d = μ + L z` row by row in `f64`, on the same
    /// `f32` normals in the same order of use.
    fn reference(mu: &[f64], l: &DMatrix<f64>, draws: usize, seed: u64) -> usize {
        let n = mu.len();
        let mut hits = 0;
        for b in 0..draws.div_ceil(DRAW_BLOCK) {
            let k = DRAW_BLOCK.min(draws - b * DRAW_BLOCK);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(b as u64);
            // Same consumption order as `Work::count`: block by block, live draws only.
            let mut z = vec![vec![0.0_f64; n]; k];
            let mut alive: Vec<usize> = (0..k).collect();
            let mut a0 = 0;
            while a0 < n && !alive.is_empty() {
                let a1 = (a0 + CANDIDATE_BLOCK).min(n);
                for &c in &alive {
                    for x in &mut z[c][a0..a1] {
                        let normal: f32 = StandardNormal.sample(&mut rng);
                        *x = f64::from(normal);
                    }
                }
                alive.retain(|&c| {
                    (a0..a1)
                        .all(|a| mu[a] + (0..=a).map(|j| l[(a, j)] * z[c][j]).sum::<f64>() < 0.0)
                });
                a0 = a1;
            }
            hits += alive.len();
        }
        hits
    }

    fn lower(n: usize, seed: u64) -> DMatrix<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let g = DMatrix::<f64>::from_fn(n, n, |_, _| StandardNormal.sample(&mut rng));
        let cov = &g * g.transpose() / n as f64 + DMatrix::identity(n, n) * 0.1;
        cov.cholesky()
            .map_or_else(|| DMatrix::identity(n, n), |c| c.l())
    }

    #[test]
    fn blocked_count_equals_the_row_by_row_count() {
        for (n, draws) in [(1, 50), (5, 2500), (31, 1200), (33, 3000), (100, 2100)] {
            let l = lower(n, n as u64);
            let mu: Vec<f64> = (0..n).map(|a| -0.3 - 0.05 * a as f64).collect();
            let got = count_best(&mu, &l, draws, 7);
            let want = reference(&mu, &l, draws, 7);
            // f32 rounding may move a draw within ~1e-7 of the boundary (module docs).
            assert!(got.abs_diff(want) <= 1, "n = {n}: {got} vs {want}");
            assert!(got > 0 && got < draws, "n = {n}: {got} of {draws}");
        }
    }

    #[test]
    fn independent_candidates_give_the_product_of_their_probabilities() {
        // d_a ~ N(−2, 1) independently: P(all < 0) = Φ(2)^n.
        const N: i32 = 40;
        let n = N as usize;
        let l = DMatrix::<f64>::identity(n, n);
        let mu = vec![-2.0; n];
        let draws = 200_000;
        let p = count_best(&mu, &l, draws, 3) as f64 / draws as f64;
        let expected = 0.977_249_868_051_820_8_f64.powi(N);
        let sd = (expected * (1.0 - expected) / draws as f64).sqrt();
        assert!((p - expected).abs() < 5.0 * sd, "{p} vs {expected}");
    }
}
