//! The joint Newton fit against plain EM (the fit of the first Crowd-BT version), and its
//! optimality checked by finite differences of an objective written out here.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Problem, ReliabilityPrior, Solver, fit_problem};
use crate::{Comparison, FitParams, annotated_comparisons};

/// The log-posterior from the model's definition (module docs), independent of the fit code.
fn objective(
    data: &[Comparison],
    who: &[usize],
    alpha: f64,
    prior: &ReliabilityPrior,
    theta: &[f64],
    eta: &[f64],
) -> f64 {
    let mut v = -alpha * theta.iter().map(|t| t * t).sum::<f64>();
    for (c, &k) in data.iter().zip(who) {
        let q = 1.0 / (1.0 + (theta[c.loser] - theta[c.winner]).exp());
        v += c.weight * (eta[k] * q + (1.0 - eta[k]) * (1.0 - q)).ln();
    }
    let term = |k: f64, x: f64| if k > 0.0 { k * x.ln() } else { 0.0 };
    v + eta
        .iter()
        .map(|&e| term(prior.a - 1.0, e) + term(prior.b - 1.0, 1.0 - e))
        .sum::<f64>()
}

/// Fits with both solvers; checks Newton's posterior is at least EM's, that the two agree to
/// `tol`, and that Newton's result is stationary (projected onto `η ≤ 1`).
fn compare(
    n_items: usize,
    data: &[Comparison],
    who: &[usize],
    n_annotators: usize,
    (params, prior): (FitParams, ReliabilityPrior),
    tol: f64,
) {
    let problem = Problem::new(n_items, data, who, n_annotators).unwrap();
    let em = fit_problem(&problem, &params, &prior, None, Solver::Em).unwrap();
    let nt = fit_problem(&problem, &params, &prior, None, Solver::Newton).unwrap();
    let eta = |f: &super::CrowdFit| f.reliability.iter().map(|r| r.eta).collect::<Vec<_>>();
    let (em_eta, nt_eta) = (eta(&em), eta(&nt));
    let value = |theta: &[f64], eta: &[f64]| objective(data, who, params.alpha, &prior, theta, eta);
    let (v_em, v_nt) = (
        value(&em.fit.scores, &em_eta),
        value(&nt.fit.scores, &nt_eta),
    );
    assert!(
        v_nt >= v_em - 1e-9 * (1.0 + v_em.abs()),
        "newton {v_nt} < em {v_em}"
    );
    let gap = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    assert!(
        gap(&em.fit.scores, &nt.fit.scores) <= tol,
        "θ: {:?} {:?}",
        em.fit.scores,
        nt.fit.scores
    );
    assert!(gap(&em_eta, &nt_eta) <= tol, "η: {em_eta:?} {nt_eta:?}");
    assert!(
        nt.fit.iterations < em.fit.iterations,
        "{} {}",
        nt.fit.iterations,
        em.fit.iterations
    );
    // Central differences of the objective: 0 in θ and in interior η; at η = 1, not negative.
    let h = 1e-6;
    let scale = data.len() as f64;
    for i in 0..n_items {
        let (mut up, mut down) = (nt.fit.scores.clone(), nt.fit.scores.clone());
        up[i] += h;
        down[i] -= h;
        let g = (value(&up, &nt_eta) - value(&down, &nt_eta)) / (2.0 * h);
        assert!(g.abs() <= 1e-6 * scale, "∂/∂θ{i} = {g}");
    }
    for k in 0..n_annotators {
        let e = nt_eta[k];
        let at = |x: f64| {
            let mut v = nt_eta.clone();
            v[k] = x;
            value(&nt.fit.scores, &v)
        };
        if e < 1.0 - 2.0 * h {
            let g = (at(e + h) - at(e - h)) / (2.0 * h);
            assert!(g.abs() <= 1e-6 * scale, "∂/∂η{k} = {g} at {e}");
        } else {
            assert!(e > 1.0 - 1e-9, "η{k} = {e}");
            assert!(
                at(1.0 - h) <= at(1.0) + 1e-9,
                "η{k}: the bound is not a maximum"
            );
        }
    }
}

#[test]
fn newton_matches_em_on_the_crowd_case() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/data/crowd_prefs.jsonl");
    let d = tp2p_prefs::Dataset::read_path(&path, &tp2p_prefs::ReadOptions::default()).unwrap();
    let (data, who, names) = annotated_comparisons(&d);
    let model = (FitParams::default(), ReliabilityPrior::default());
    compare(d.items().len(), &data, &who, names.len(), model, 1e-5);
}

/// Random crowds: `n_items` items, 4 annotators (two honest, one backwards, one random), with
/// ties (two half comparisons) now and then.
#[test]
fn newton_matches_em_on_random_crowds() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for case in 0..20 {
        let n_items = [5, 12, 30][case % 3];
        let strength: Vec<f64> = (0..n_items).map(|_| rng.random_range(-2.0..2.0)).collect();
        let (mut data, mut who) = (Vec::new(), Vec::new());
        for _ in 0..n_items * 15 {
            let a = rng.random_range(0..n_items);
            let b = (a + rng.random_range(1..n_items)) % n_items;
            let k = rng.random_range(0..4);
            let p = 1.0 / (1.0 + (strength[b] - strength[a]).exp());
            let says_a = match k {
                2 => !rng.random_bool(p),
                3 => rng.random_bool(0.5),
                _ => rng.random_bool(p),
            };
            let (winner, loser) = if says_a { (a, b) } else { (b, a) };
            if rng.random_bool(0.05) {
                data.push(Comparison {
                    winner,
                    loser,
                    weight: 0.5,
                });
                data.push(Comparison {
                    winner: loser,
                    loser: winner,
                    weight: 0.5,
                });
                who.extend([k, k]);
            } else {
                data.push(Comparison {
                    winner,
                    loser,
                    weight: 1.0,
                });
                who.push(k);
            }
        }
        // The default priors; a flatter and a tighter strength prior; a reliability prior with
        // b > 1.
        let model = match case % 5 {
            0 | 1 => (FitParams::default(), ReliabilityPrior::default()),
            4 => (
                FitParams {
                    alpha: 2.0,
                    ..FitParams::default()
                },
                ReliabilityPrior::default(),
            ),
            2 => (
                FitParams {
                    alpha: 0.05,
                    ..FitParams::default()
                },
                ReliabilityPrior::default(),
            ),
            _ => (FitParams::default(), ReliabilityPrior { a: 3.0, b: 1.5 }),
        };
        compare(n_items, &data, &who, 4, model, 1e-4);
    }
}
