//! Hand-checked Bradley–Terry cases: closed forms, identifiability, ties, weights, termination.

use tp2p_bt::{
    Comparison, FitError, FitParams, Method, Model, ParamError, SummaryOptions, Termination,
    check_identifiability, fit, infer, summarize,
};

fn c(winner: usize, loser: usize) -> Comparison {
    Comparison {
        winner,
        loser,
        weight: 1.0,
    }
}

fn cw(winner: usize, loser: usize, weight: f64) -> Comparison {
    Comparison {
        winner,
        loser,
        weight,
    }
}

fn tie(a: usize, b: usize) -> [Comparison; 2] {
    [cw(a, b, 0.5), cw(b, a, 0.5)]
}

fn params(method: Method, alpha: f64) -> FitParams {
    FitParams::new(method, alpha, 1e-12, 100_000).unwrap()
}

const METHODS: &[Method] = Method::ALL;

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// Standard normal CDF via erf's Abramowitz–Stegun 7.1.26 (|error| < 1.5e-7).
fn normal_cdf(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    if x >= 0.0 {
        0.5 * (1.0 + erf)
    } else {
        0.5 * (1.0 - erf)
    }
}

#[test]
fn three_cycle_mle_is_all_equal() {
    let data = [c(0, 1), c(1, 2), c(2, 0)];
    for &m in METHODS {
        let f = fit(3, &data, &params(m, 0.0)).unwrap();
        assert_eq!(f.termination, Termination::Converged);
        for s in &f.scores {
            assert!(s.abs() < 1e-9, "{m}: {:?}", f.scores);
        }
        // Each comparison has probability 1/2: log L = 3 log(1/2).
        assert!((f.log_likelihood - 3.0 * 0.5f64.ln()).abs() < 1e-9);
    }
}

#[test]
fn two_items_closed_form_log_odds() {
    // MLE: θ0 − θ1 = ln(w01 / w10), here with integer and fractional weights.
    for (data, want) in [
        (vec![c(0, 1), c(0, 1), c(0, 1), c(1, 0)], 3f64.ln()),
        (vec![cw(0, 1, 2.5), cw(1, 0, 0.5)], 5f64.ln()),
        (vec![c(1, 0), c(1, 0), c(0, 1)], -(2f64.ln())),
    ] {
        for &m in METHODS {
            let f = fit(2, &data, &params(m, 0.0)).unwrap();
            let d = f.scores[0] - f.scores[1];
            assert!((d - want).abs() < 1e-9, "{m}: {d} vs {want}");
            assert!((f.scores[0] + f.scores[1]).abs() < 1e-12, "centred");
        }
    }
}

#[test]
fn two_items_map_solves_penalised_stationarity() {
    // F = α(θ0² + θ1²) − 3 log σ(d) − log σ(−d); at the optimum θ0 = −θ1 = d/2 and
    // α d + 4σ(d) − 3 = 0. Solve by bisection, independently of the Newton code.
    let alpha = 0.5;
    let g = |d: f64| alpha * d + 4.0 * sigmoid(d) - 3.0;
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    let data = [c(0, 1), c(0, 1), c(0, 1), c(1, 0)];
    let f = fit(2, &data, &params(Method::Map, alpha)).unwrap();
    assert!((f.scores[0] - f.scores[1] - lo).abs() < 1e-9);
}

#[test]
fn undefeated_item_without_prior_is_no_mle() {
    let data = [c(0, 1), c(0, 2), c(1, 2), c(2, 1)];
    for &m in METHODS {
        let err = fit(3, &data, &params(m, 0.0)).unwrap_err();
        let FitError::NoMle {
            reason,
            identifiability,
        } = &err
        else {
            panic!("expected NoMle, got {err:?}");
        };
        assert_eq!(identifiability.never_lose, vec![0]);
        assert!(identifiability.never_win.is_empty());
        assert_eq!(identifiability.n_strong_components, 2);
        assert!(reason.contains("never losing: [0]"), "{reason}");
        assert!(err.to_string().contains("alpha > 0"), "{err}");
        // With a prior it fits, and the undefeated item comes first.
        let f = fit(3, &data, &params(m, 0.5)).unwrap();
        assert!(f.scores[0] > f.scores[1] && f.scores[0] > f.scores[2]);
    }
}

#[test]
fn identifiability_components() {
    // {0,1} and {2,3} play only among themselves; item 4 is never judged.
    let data = [c(0, 1), c(1, 0), c(2, 3), c(3, 2), c(2, 3)];
    let id = check_identifiability(5, &data);
    assert_eq!(id.n_weak_components, 2);
    assert_eq!(id.n_strong_components, 2);
    assert_eq!(id.strong_components, vec![vec![0, 1], vec![2, 3]]);
    assert_eq!(id.unjudged, vec![4]);
    assert_eq!(id.n_judged, 4);
    assert!(!id.mle_exists);
    assert!(id.explain().contains("2 groups"), "{}", id.explain());

    let cyc = check_identifiability(3, &[c(0, 1), c(1, 2), c(2, 0)]);
    assert!(cyc.mle_exists);
    assert_eq!(cyc.n_strong_components, 1);
    assert_eq!(cyc.n_weak_components, 1);

    let chain = check_identifiability(3, &[c(0, 1), c(1, 2)]);
    assert_eq!(chain.never_lose, vec![0]);
    assert_eq!(chain.never_win, vec![2]);
    assert_eq!(chain.n_strong_components, 3);
    assert_eq!(chain.n_weak_components, 1);

    // Invalid comparisons are skipped and counted, never panic.
    let bad = check_identifiability(2, &[c(0, 7), c(1, 1), cw(0, 1, f64::NAN), c(0, 1)]);
    assert_eq!(bad.ignored_comparisons, 3);
    assert_eq!(bad.n_comparisons, 1);

    let empty = check_identifiability(2, &[]);
    assert!(!empty.mle_exists);
}

#[test]
fn ties_are_half_wins() {
    // A tie alone: equal scores. One win plus one tie: W0 = 1.5, W1 = 0.5 ⇒ d = ln 3.
    for &m in METHODS {
        let f = fit(2, &tie(0, 1), &params(m, 0.0)).unwrap();
        assert!((f.scores[0] - f.scores[1]).abs() < 1e-12);
        let mut data = tie(0, 1).to_vec();
        data.push(c(0, 1));
        let f = fit(2, &data, &params(m, 0.0)).unwrap();
        assert!((f.scores[0] - f.scores[1] - 3f64.ln()).abs() < 1e-9, "{m}");
        // A tie makes the otherwise undefeated item 0 lose half a game: the MLE exists.
        assert!(check_identifiability(2, &data).mle_exists);
    }
}

#[test]
fn weights_equal_repetition() {
    let base = [
        c(0, 1),
        c(1, 2),
        c(2, 0),
        c(0, 2),
        c(3, 0),
        c(1, 3),
        c(2, 3),
    ];
    let mut doubled = Vec::new();
    let mut weighted = Vec::new();
    for x in base {
        let k = if x.winner == 0 { 3.0 } else { 1.0 };
        weighted.push(cw(x.winner, x.loser, k));
        for _ in 0..(if x.winner == 0 { 3 } else { 1 }) {
            doubled.push(x);
        }
    }
    for &m in METHODS {
        for alpha in [0.0, 0.3] {
            let a = fit(4, &doubled, &params(m, alpha)).unwrap();
            let b = fit(4, &weighted, &params(m, alpha)).unwrap();
            for (x, y) in a.scores.iter().zip(&b.scores) {
                assert!((x - y).abs() < 1e-9, "{m} {alpha}");
            }
            assert!((a.log_likelihood - b.log_likelihood).abs() < 1e-9);
        }
    }
    // MAP: scaling all weights and α by k leaves the minimiser unchanged.
    let scaled: Vec<Comparison> = base.iter().map(|x| cw(x.winner, x.loser, 4.0)).collect();
    let a = fit(4, &base, &params(Method::Map, 0.5)).unwrap();
    let b = fit(4, &scaled, &params(Method::Map, 2.0)).unwrap();
    for (x, y) in a.scores.iter().zip(&b.scores) {
        assert!((x - y).abs() < 1e-9);
    }
}

#[test]
fn max_iterations_is_data_not_error() {
    let data = [c(0, 1), c(0, 1), c(1, 2), c(2, 0), c(2, 1)];
    for &m in METHODS {
        let p = FitParams::new(m, 0.1, 1e-12, 1).unwrap();
        let f = fit(3, &data, &p).unwrap();
        assert_eq!(f.termination, Termination::MaxIterations, "{m}");
        assert_eq!(f.iterations, 1);
        assert!(f.final_delta > 1e-12);
        assert!(f.scores.iter().sum::<f64>().abs() < 1e-12);
    }
    // One MM step from θ = 0 is choix's first update: log((W + α)/(D + α)), centred, with
    // D_i = (#comparisons of i) / 2 since all weights are 1.
    let f = fit(
        3,
        &data,
        &FitParams::new(Method::Mm, 0.1, 1e-12, 1).unwrap(),
    )
    .unwrap();
    let raw: Vec<f64> = [(2.0, 1.5), (1.0, 2.0), (2.0, 1.5)]
        .iter()
        .map(|(w, d): &(f64, f64)| ((w + 0.1) / (d + 0.1)).ln())
        .collect();
    let mean = raw.iter().sum::<f64>() / 3.0;
    for (got, r) in f.scores.iter().zip(&raw) {
        assert!((got - (r - mean)).abs() < 1e-12);
    }
}

#[test]
fn invalid_inputs_are_typed_errors() {
    assert!(matches!(
        FitParams::new(Method::Map, -1.0, 1e-9, 10),
        Err(ParamError::Alpha { .. })
    ));
    assert!(matches!(
        FitParams::new(Method::Map, f64::INFINITY, 1e-9, 10),
        Err(ParamError::Alpha { .. })
    ));
    assert!(matches!(
        FitParams::new(Method::Mm, 0.5, f64::NAN, 10),
        Err(ParamError::Tol { .. })
    ));
    assert!(matches!(
        FitParams::new(Method::Mm, 0.5, 0.0, 10),
        Err(ParamError::Tol { .. })
    ));
    assert!(matches!(
        FitParams::new(Method::Mm, 0.5, 1e-9, 0),
        Err(ParamError::MaxIter { .. })
    ));
    let bad_params = FitParams {
        max_iter: 0,
        ..FitParams::default()
    };
    assert!(matches!(
        fit(2, &[c(0, 1)], &bad_params),
        Err(FitError::Params(ParamError::MaxIter { max_iter: 0 }))
    ));
    let p = FitParams::default();
    assert_eq!(
        fit(2, &[c(0, 1), c(0, 2)], &p),
        Err(FitError::ItemOutOfRange {
            index: 1,
            item: 2,
            n_items: 2
        })
    );
    assert_eq!(
        fit(2, &[c(1, 1)], &p),
        Err(FitError::SelfComparison { index: 0, item: 1 })
    );
    assert!(matches!(
        fit(2, &[cw(0, 1, 0.0)], &p),
        Err(FitError::InvalidWeight { index: 0, .. })
    ));
    assert_eq!(fit(0, &[], &p), Err(FitError::NoItems));
    assert_eq!("MAP".parse::<Method>(), Ok(Method::Map));
    assert!("newton".parse::<Method>().is_err());
}

/// The names of `Method` and `Model`: each variant's name parses back in any case and is its
/// serde name; the aliases and the errors are as they were when `FromStr` was written by hand.
#[test]
fn method_and_model_names() {
    assert_eq!(Method::ALL, [Method::Mm, Method::Map]);
    assert_eq!(Model::ALL, [Model::Bt, Model::CrowdBt]);
    for &m in Method::ALL {
        assert_eq!(m.as_str().parse::<Method>(), Ok(m));
        assert_eq!(m.as_str().to_uppercase().parse::<Method>(), Ok(m));
        assert_eq!(serde_json::to_value(m).unwrap(), m.as_str());
    }
    for &m in Model::ALL {
        assert_eq!(m.as_str().parse::<Model>(), Ok(m));
        assert_eq!(m.to_string().to_uppercase().parse::<Model>(), Ok(m));
        assert_eq!(serde_json::to_value(m).unwrap(), m.as_str());
    }
    assert_eq!([Method::Mm.as_str(), Method::Map.as_str()], ["mm", "map"]);
    assert_eq!(
        [Model::Bt.as_str(), Model::CrowdBt.as_str()],
        ["bt", "crowd-bt"]
    );
    for alias in ["opt", "Opt", "OPT"] {
        assert_eq!(alias.parse::<Method>(), Ok(Method::Map));
    }
    for alias in ["crowd_bt", "CROWD_BT", "crowdbt", "CrowdBT"] {
        assert_eq!(alias.parse::<Model>(), Ok(Model::CrowdBt));
    }
    assert_eq!(
        "newton".parse::<Method>().unwrap_err().to_string(),
        "unknown method \"newton\" (expected \"mm\" or \"map\")"
    );
    assert_eq!(
        "crowd bt".parse::<Model>().unwrap_err().to_string(),
        "unknown model \"crowd bt\" (expected \"bt\" or \"crowd-bt\")"
    );
    assert_eq!(
        "".parse::<Model>(),
        Err(ParamError::UnknownModel {
            name: String::new()
        })
    );
}

#[test]
fn degenerate_sizes() {
    let f = fit(1, &[], &params(Method::Map, 0.0)).unwrap();
    assert_eq!(f.scores, vec![0.0]);
    for &m in METHODS {
        let f = fit(3, &[], &params(m, 0.5)).unwrap();
        assert_eq!(f.termination, Termination::Converged);
        assert!(f.scores.iter().all(|s| s.abs() < 1e-15));
    }
}

#[test]
fn default_is_map_with_unit_normal_prior() {
    let d = FitParams::default();
    assert_eq!(d.method, Method::Map);
    assert!((d.alpha - 0.5).abs() < f64::EPSILON);
    assert!(d.check().is_ok());
}

#[test]
fn laplace_two_items_closed_form() {
    let data = [c(0, 1), c(0, 1), c(0, 1), c(1, 0)];
    let opts = SummaryOptions {
        sensitivity: false,
        ..SummaryOptions::default()
    };
    // α = 0: d̂ = ln 3, p = 3/4, information c = 4 p (1 − p) = 3/4; var(d) = 1/c,
    // var(θ0) = var(d)/4; P(θ0 > θ1) = Φ(d̂ / sd(d)).
    let p = params(Method::Map, 0.0);
    let f = fit(2, &data, &p).unwrap();
    let s = summarize(2, &data, &p, &f, &opts).unwrap();
    let var_d: f64 = 4.0 / 3.0;
    assert!((s.top.margin_se.unwrap() - var_d.sqrt()).abs() < 1e-9);
    assert!((s.items[0].se.unwrap() - (var_d / 4.0).sqrt()).abs() < 1e-9);
    assert!((s.items[1].se.unwrap() - (var_d / 4.0).sqrt()).abs() < 1e-9);
    assert_eq!(s.top.item, 0);
    assert_eq!(s.top.runner_up, Some(1));
    assert!((s.top.margin.unwrap() - 3f64.ln()).abs() < 1e-9);
    let want = normal_cdf(3f64.ln() / var_d.sqrt());
    let got = s.top.p_best.unwrap();
    assert!((got - want).abs() < 0.015, "{got} vs {want}");
    assert_eq!(s.top.p_best_draws, 10_000);
    assert!((s.items[0].wins - 3.0).abs() < 1e-12 && (s.items[0].losses - 1.0).abs() < 1e-12);

    // MAP α = 0.5: H = 2αI + c(e0 − e1)(e0 − e1)ᵀ ⇒ var(d) = 1/(α + c), c from the fitted p.
    let p = params(Method::Map, 0.5);
    let f = fit(2, &data, &p).unwrap();
    let s = summarize(2, &data, &p, &f, &opts).unwrap();
    let prob = sigmoid(f.scores[0] - f.scores[1]);
    let cinfo = 4.0 * prob * (1.0 - prob);
    assert!((s.top.margin_se.unwrap() - (1.0 / (0.5 + cinfo)).sqrt()).abs() < 1e-9);
}

#[test]
fn three_cycle_p_best_is_one_third() {
    let data = [c(0, 1), c(1, 2), c(2, 0)];
    let p = params(Method::Map, 0.0);
    let inf = infer(3, &data, &p, &SummaryOptions::default()).unwrap();
    let top = &inf.summary.top;
    assert_eq!(top.item, 0);
    assert_eq!(top.tied_with, vec![1, 2]);
    assert_eq!(inf.summary.ranking, vec![0, 1, 2]);
    assert!(
        (top.p_best.unwrap() - 1.0 / 3.0).abs() < 0.02,
        "{:?}",
        top.p_best
    );
    let sens = inf.summary.sensitivity.unwrap();
    assert!(!sens.sigma_max_flips, "ties must not count as flips");
    assert_eq!(sens.points.len(), 4);
}

#[test]
fn sensitivity_flags_prior_driven_sigma_max() {
    // Item 0 is undefeated on one judgment; item 1 has a strong 9–1 record against item 2.
    // Weak prior: the single unbeaten win dominates; strong prior: the long record does.
    let mut data = vec![c(0, 2)];
    data.extend(std::iter::repeat_n(c(1, 2), 9));
    data.push(c(2, 1));
    let p = params(Method::Map, 0.5);
    let f = fit(3, &data, &p).unwrap();
    let s = summarize(3, &data, &p, &f, &SummaryOptions::default()).unwrap();
    let sens = s.sensitivity.unwrap();
    let argmaxes: Vec<usize> = sens.points.iter().map(|x| x.argmax).collect();
    assert!(sens.sigma_max_flips, "{argmaxes:?}");
    assert_eq!(argmaxes.first(), Some(&0));
    assert_eq!(argmaxes.last(), Some(&1));

    // A clear winner does not flip.
    let clear: Vec<Comparison> = std::iter::repeat_n([c(0, 1), c(0, 2), c(1, 2)], 5)
        .flatten()
        .chain([c(1, 0), c(2, 1), c(2, 0)])
        .collect();
    let f = fit(3, &clear, &p).unwrap();
    let s = summarize(3, &clear, &p, &f, &SummaryOptions::default()).unwrap();
    assert!(!s.sensitivity.unwrap().sigma_max_flips);
}

#[test]
fn dense_limit_drops_only_standard_errors() {
    let data = [c(0, 1), c(1, 2), c(2, 0), c(0, 2)];
    let p = FitParams::default();
    let f = fit(3, &data, &p).unwrap();
    let opts = SummaryOptions {
        dense_limit: 2,
        sensitivity: false,
        ..SummaryOptions::default()
    };
    let dense = SummaryOptions {
        sensitivity: false,
        ..SummaryOptions::default()
    };
    let s = summarize(3, &data, &p, &f, &opts).unwrap();
    let d = summarize(3, &data, &p, &f, &dense).unwrap();
    assert!(s.items.iter().all(|i| i.se.is_none()));
    assert!(s.top.se.is_none());
    assert!(matches!(
        s.uncertainty_unavailable,
        Some(tp2p_bt::Unavailable::DenseLimit {
            n_items: 3,
            limit: 2
        })
    ));
    assert!(
        s.uncertainty_unavailable
            .unwrap()
            .to_string()
            .contains("exceeds")
    );
    assert!(d.uncertainty_unavailable.is_none());
    // P(best) and the margin come from sparse solves: the same numbers as the dense path.
    assert_eq!(s.top.p_best_candidates, d.top.p_best_candidates);
    assert!((s.top.p_best.unwrap() - d.top.p_best.unwrap()).abs() < 1e-12);
    assert!((s.top.margin_se.unwrap() - d.top.margin_se.unwrap()).abs() < 1e-9);
    assert!(s.sensitivity.is_none());
    assert_eq!(
        summarize(4, &data, &p, &f, &opts),
        Err(FitError::ScoresLength {
            n_items: 4,
            scores: 3
        })
    );
}

#[test]
fn json_field_names_are_stable() {
    let data = [c(0, 1), c(1, 2), c(2, 0), c(0, 2)];
    let inf = infer(3, &data, &FitParams::default(), &SummaryOptions::default()).unwrap();
    let v = serde_json::to_value(&inf).unwrap();
    assert_eq!(v["fit"]["method"], "map");
    assert_eq!(v["fit"]["termination"], "converged");
    assert!(v["fit"]["scores"].is_array());
    assert!(v["identifiability"]["mle_exists"].as_bool().unwrap());
    for key in [
        "p_best",
        "margin",
        "margin_se",
        "runner_up",
        "item",
        "tied_with",
    ] {
        assert!(v["summary"]["top"].get(key).is_some(), "{key}");
    }
    for key in ["item", "rank", "score", "se", "wins", "losses"] {
        assert!(v["summary"]["items"][0].get(key).is_some(), "{key}");
    }
    assert!(v["summary"]["sensitivity"]["sigma_max_flips"].is_boolean());
}

#[test]
fn mm_with_prior_matches_its_fixed_point_equation() {
    // Independent check of choix's MM semantics: at the fixed point,
    // θ = centre(log((W + α)/(D + α))) with D_i = Σ 1/(w_i + w_j), w = n·softmax(θ).
    let data = [
        c(0, 1),
        c(0, 2),
        c(1, 2),
        c(3, 1),
        c(0, 3),
        c(2, 3),
        c(2, 3),
    ];
    let alpha = 0.7;
    let f = fit(4, &data, &params(Method::Mm, alpha)).unwrap();
    let e: Vec<f64> = f.scores.iter().map(|t| t.exp()).collect();
    let sum: f64 = e.iter().sum();
    let w: Vec<f64> = e.iter().map(|x| 4.0 * x / sum).collect();
    let mut wins = [0.0; 4];
    let mut den = [0.0; 4];
    for x in &data {
        wins[x.winner] += 1.0;
        let v = 1.0 / (w[x.winner] + w[x.loser]);
        den[x.winner] += v;
        den[x.loser] += v;
    }
    let raw: Vec<f64> = (0..4)
        .map(|i| ((wins[i] + alpha) / (den[i] + alpha)).ln())
        .collect();
    let mean = raw.iter().sum::<f64>() / 4.0;
    for (s, r) in f.scores.iter().zip(&raw) {
        assert!((s - (r - mean)).abs() < 1e-10);
    }
}
