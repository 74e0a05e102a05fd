//! The Laplace posterior against independent references: standard errors and the margin's
//! standard error against nalgebra's plain dense inverse of the information matrix (built here
//! from the fitted scores), the sparse path's P(best) against the dense path's, and P(best)
//! against plain Monte Carlo over the whole reference posterior.

#![allow(clippy::many_single_char_names)] // the names of the formulas (H, K, P, θ, i, j)

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tp2p_bt::{Comparison, Fit, FitParams, Method, SummaryOptions, fit, summarize};

/// `m` comparisons among `n` items, true strengths in [−2, 2], Bradley–Terry outcomes.
fn random_data(n: usize, m: usize, seed: u64) -> Vec<Comparison> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let theta: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
    (0..m)
        .map(|_| {
            let i = rng.random_range(0..n);
            let j = (i + rng.random_range(1..n)) % n;
            let p = 1.0 / (1.0 + (theta[j] - theta[i]).exp());
            let (winner, loser) = if rng.random::<f64>() < p {
                (i, j)
            } else {
                (j, i)
            };
            Comparison {
                winner,
                loser,
                weight: 1.0,
            }
        })
        .collect()
}

/// `P H⁻¹ P` by nalgebra's LU inverse, `H` assembled per comparison (not per pair).
fn reference_covariance(n: usize, data: &[Comparison], f: &Fit) -> DMatrix<f64> {
    let mut h = DMatrix::<f64>::zeros(n, n);
    for c in data {
        let (i, j) = (c.winner, c.loser);
        let p = 1.0 / (1.0 + (f.scores[j] - f.scores[i]).exp());
        let v = c.weight * p * (1.0 - p);
        h[(i, i)] += v;
        h[(j, j)] += v;
        h[(i, j)] -= v;
        h[(j, i)] -= v;
    }
    match f.method {
        Method::Map => {
            for i in 0..n {
                h[(i, i)] += 2.0 * f.alpha;
            }
        }
        Method::Mm => {
            let max = f.scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let e: Vec<f64> = f.scores.iter().map(|t| (t - max).exp()).collect();
            let sum: f64 = e.iter().sum();
            for i in 0..n {
                h[(i, i)] += f.alpha * n as f64 * e[i] / sum;
            }
        }
    }
    let k = h.try_inverse().expect("H is positive definite");
    let p = DMatrix::<f64>::identity(n, n) - DMatrix::from_element(n, n, 1.0 / n as f64);
    &p * k * &p
}

#[test]
fn standard_errors_match_a_dense_inverse() {
    // 200 items: two 96-wide blocks and a ragged last one.
    for (method, alpha, seed) in [
        (Method::Map, 0.5, 1),
        (Method::Map, 0.05, 2),
        (Method::Mm, 1.0, 3),
    ] {
        let n = 200;
        let data = random_data(n, 3000, seed);
        let params = FitParams::new(method, alpha, 1e-10, 10_000).unwrap();
        let f = fit(n, &data, &params).unwrap();
        let opts = SummaryOptions {
            sensitivity: false,
            draws: 0,
            ..SummaryOptions::default()
        };
        let s = summarize(n, &data, &params, &f, &opts).unwrap();
        let sigma = reference_covariance(n, &data, &f);
        for item in &s.items {
            let want = sigma[(item.item, item.item)].sqrt();
            let got = item.se.unwrap();
            assert!(
                (got - want).abs() < 1e-9 * (1.0 + want),
                "{method} se #{}: {got} vs {want}",
                item.item
            );
        }
        let (t, r) = (s.top.item, s.top.runner_up.unwrap());
        let want = (sigma[(t, t)] + sigma[(r, r)] - 2.0 * sigma[(t, r)]).sqrt();
        assert!(
            (s.top.margin_se.unwrap() - want).abs() < 1e-9,
            "{method} margin se"
        );
    }
}

#[test]
fn sparse_p_best_matches_dense() {
    for seed in [4, 5] {
        let n = 100;
        let data = random_data(n, 800, seed);
        let params = FitParams::default();
        let f = fit(n, &data, &params).unwrap();
        let dense = SummaryOptions {
            sensitivity: false,
            draws: 2000,
            ..SummaryOptions::default()
        };
        let sparse = SummaryOptions {
            dense_limit: 10,
            ..dense
        };
        let d = summarize(n, &data, &params, &f, &dense).unwrap();
        let s = summarize(n, &data, &params, &f, &sparse).unwrap();
        assert!(s.items.iter().all(|i| i.se.is_none()));
        let (pd, ps) = (d.top.p_best.unwrap(), s.top.p_best.unwrap());
        assert!(
            pd > 0.0 && pd < 1.0,
            "seed {seed}: P(best) = {pd} tests nothing"
        );
        // Same candidates and covariance (to CG accuracy), same draws: equal up to draws that
        // fall within round-off of the boundary.
        assert_eq!(
            d.top.p_best_candidates, s.top.p_best_candidates,
            "seed {seed}"
        );
        assert!((pd - ps).abs() <= 2.0 / 2000.0, "seed {seed}: {pd} vs {ps}");
        assert!((d.top.margin_se.unwrap() - s.top.margin_se.unwrap()).abs() < 1e-7);
    }
}

/// P(best) against plain Monte Carlo on the whole reference posterior: draw every score
/// `θ ~ N(θ̂, P H⁻¹ P)` (nalgebra's Cholesky of the reference covariance, another random stream)
/// and count the draws whose argmax is the top item. `summarize` screens candidates, blocks the
/// draws and checks them in f32; none of that may move the estimate beyond Monte Carlo error.
#[test]
fn p_best_matches_plain_monte_carlo_on_the_full_posterior() {
    use rand_distr::{Distribution, StandardNormal};
    // 48 items with few comparisons: many close competitors (more than one candidate block).
    for (n, m, seed) in [(48, 500, 11)] {
        let data = random_data(n, m, seed);
        let params = FitParams::default();
        let f = fit(n, &data, &params).unwrap();
        let opts = SummaryOptions {
            sensitivity: false,
            draws: 40_000,
            ..SummaryOptions::default()
        };
        let s = summarize(n, &data, &params, &f, &opts).unwrap();
        let got = s.top.p_best.unwrap();
        assert!(
            s.top.p_best_candidates > 32,
            "{n}: only {} candidates",
            s.top.p_best_candidates
        );
        // The centred covariance is singular along 1; add a tiny ridge (it moves every score
        // alike, which cannot change an argmax).
        let sigma = reference_covariance(n, &data, &f) + DMatrix::from_element(n, n, 1e-9);
        let l = (sigma + DMatrix::<f64>::identity(n, n) * 1e-12)
            .cholesky()
            .unwrap()
            .l();
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let draws = 60_000_usize;
        let mut hits = 0;
        for _ in 0..draws {
            let z = nalgebra::DVector::<f64>::from_fn(n, |_, _| StandardNormal.sample(&mut rng));
            let theta = &l * z;
            let best = (0..n)
                .max_by(|&a, &b| (f.scores[a] + theta[a]).total_cmp(&(f.scores[b] + theta[b])))
                .unwrap();
            hits += usize::from(best == s.top.item);
        }
        let want = hits as f64 / draws as f64;
        let se = (want * (1.0 - want) * (1.0 / draws as f64 + 1.0 / 40_000.0)).sqrt();
        assert!(
            want > 0.05 && want < 0.95,
            "{n}: P(best) = {want} tests little"
        );
        assert!(
            (got - want).abs() < 4.0 * se,
            "{n}: P(best) {got} vs plain Monte Carlo {want} (se {se})"
        );
    }
}
