//! The crowd case of issue 21: 117 judgments over 9 warehouse words, two honest annotators
//! with 5% mistakes and a third (70 questions) who answers backwards 95% of the time.
//! Bradley–Terry follows the majority of answers and misses the task; Crowd-BT finds the task
//! and the third annotator's low reliability. The dataset is generated here (seeded
//! `ChaCha8Rng`) and checked in as `examples/data/crowd_prefs.jsonl`; the first test fails if
//! the two drift apart (`TP2P_REGENERATE=1` rewrites the file).

#![allow(clippy::float_cmp)]

use std::path::{Path, PathBuf};

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tp2p_bt::{
    Comparison, CrowdError, FitParams, Model, ReliabilityPrior, SummaryOptions, fit_crowd,
    rank_with,
};
use tp2p_prefs::{Dataset, DatasetBuilder, NewJudgment, ReadOptions};

const TASK: &str = "pickup_key open_door close_door drop_key pickup_box";

/// The candidates, best first: their true utility is `8 − index`.
const WORDS: [&str; 9] = [
    TASK,
    "pickup_key open_door close_door drop_key",
    "pickup_key open_door close_door pickup_box",
    "pickup_key open_door drop_key pickup_box",
    "pickup_key open_door close_door",
    "pickup_key open_door",
    "pickup_key",
    "pickup_box",
    "pickup_ball",
];

/// (annotator, judgments, probability of answering against the truth).
const CROWD: [(&str, usize, f64); 3] = [("ann", 24, 0.05), ("bob", 23, 0.05), ("cy", 70, 0.95)];

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/data/crowd_prefs.jsonl")
}

/// The dataset: uniformly random pairs of distinct words shown in random order, annotators in
/// a shuffled order, each answer the better word except with the annotator's flip rate.
fn generate() -> Dataset {
    generate_from(&CROWD, 21, "crowd_prefs.jsonl")
}

/// [`generate`] for another crowd and seed.
fn generate_from(crowd: &[(&str, usize, f64)], seed: u64, source: &str) -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut who: Vec<usize> = crowd
        .iter()
        .enumerate()
        .flat_map(|(k, &(_, n, _))| std::iter::repeat_n(k, n))
        .collect();
    who.shuffle(&mut rng);
    let words: Vec<Vec<String>> = WORDS
        .iter()
        .map(|w| w.split(' ').map(str::to_owned).collect())
        .collect();
    let mut builder = DatasetBuilder::new(source);
    for (q, &k) in who.iter().enumerate() {
        let a = rng.random_range(0..WORDS.len());
        let b = (a + rng.random_range(1..WORDS.len())) % WORDS.len();
        // The lower index is the better word.
        let (better, worse) = (a.min(b), a.max(b));
        let (name, _, flip) = crowd[k];
        let (preferred, rejected) = if rng.random_bool(flip) {
            (worse, better)
        } else {
            (better, worse)
        };
        let id = format!("q{}", q + 1);
        builder
            .push(&NewJudgment {
                preferred: &words[preferred],
                rejected: &words[rejected],
                annotator: Some(name),
                id: Some(&id),
                ..NewJudgment::default()
            })
            .unwrap();
    }
    builder.build().unwrap()
}

#[test]
fn the_fixture_is_the_generator_output() {
    let mut bytes = Vec::new();
    generate().write_jsonl(&mut bytes).unwrap();
    if std::env::var_os("TP2P_REGENERATE").is_some() {
        std::fs::write(fixture(), &bytes).unwrap();
    }
    let on_disk = std::fs::read(fixture()).unwrap();
    assert!(
        on_disk == bytes,
        "examples/data/crowd_prefs.jsonl differs from the generator (TP2P_REGENERATE=1 rewrites it)"
    );
    assert_eq!(String::from_utf8(bytes).unwrap().lines().count(), 117);
}

fn read() -> Dataset {
    Dataset::read_path(&fixture(), &ReadOptions::default()).unwrap()
}

#[test]
fn bt_misses_the_task_and_crowd_bt_finds_it() {
    let d = read();
    let (params, options) = (FitParams::default(), SummaryOptions::default());
    let bt = rank_with(&d, Model::Bt, &params, &options).unwrap();
    assert_ne!(bt.sigma_max.join(" "), TASK);
    let crowd = rank_with(&d, Model::CrowdBt, &params, &options).unwrap();
    assert_eq!(crowd.sigma_max.join(" "), TASK);
    let eta: Vec<f64> = crowd
        .annotators
        .iter()
        .map(|a| a.reliability.unwrap())
        .collect();
    let names: Vec<&str> = crowd
        .annotators
        .iter()
        .map(|a| a.annotator.as_deref().unwrap())
        .collect();
    let cy = names.iter().position(|&n| n == "cy").unwrap();
    for (k, &e) in eta.iter().enumerate() {
        if k != cy {
            assert!(eta[cy] < e, "{names:?} {eta:?}");
            assert!(e > 0.8, "{names:?} {eta:?}");
        }
    }
    assert!(eta[cy] < 0.15, "{eta:?}");
    assert_eq!(crowd.annotators[cy].n, 70);
    // The consensus is the task's ranking: cy disagrees with it, the others agree.
    assert!(crowd.annotators[cy].agreement.unwrap() < 0.2);
    let p = crowd.summary.top.p_best.unwrap();
    assert!(p > 0.0 && p <= 1.0);
    // Bradley–Terry's table says the same about cy, pointing at the crowd model.
    assert!(bt.annotators.iter().all(|a| a.reliability.is_none()));
    // Bradley–Terry follows cy's majority of answers: the honest annotators disagree with it,
    // and the warning points at the crowd model.
    assert!(
        bt.warnings
            .iter()
            .any(|w| w.to_string().contains("try the crowd-bt model")),
        "{:?}",
        bt.warnings
    );
}

/// Crowd-BT with every `η = 1` fixed is Bradley–Terry: a single annotator who never
/// contradicts the fit gets a high reliability and the same ranking as `bt`.
#[test]
fn one_consistent_annotator_is_plain_bt() {
    let c = |winner, loser| Comparison {
        winner,
        loser,
        weight: 1.0,
    };
    let data = [
        c(0, 1),
        c(1, 2),
        c(0, 2),
        c(2, 3),
        c(1, 3),
        c(0, 3),
        c(3, 1),
    ];
    let params = FitParams::default();
    let crowd = fit_crowd(4, &data, &[0; 7], 1, &params, &ReliabilityPrior::default()).unwrap();
    let bt = tp2p_bt::fit(4, &data, &params).unwrap();
    let order = |s: &[f64]| {
        let mut o: Vec<usize> = (0..s.len()).collect();
        o.sort_by(|&a, &b| s[b].total_cmp(&s[a]));
        o
    };
    assert_eq!(order(&crowd.fit.scores), order(&bt.scores));
    assert!(crowd.reliability[0].eta > 0.8, "{:?}", crowd.reliability);
}

#[test]
fn crowd_bt_refuses_mm_alpha_0_and_bad_priors() {
    let data = [Comparison {
        winner: 0,
        loser: 1,
        weight: 1.0,
    }];
    let mm = FitParams {
        method: tp2p_bt::Method::Mm,
        ..FitParams::default()
    };
    let e = fit_crowd(2, &data, &[0], 1, &mm, &ReliabilityPrior::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "crowd-bt fits by maximum a posteriori (map), not mm"
    );
    let mle = FitParams {
        alpha: 0.0,
        ..FitParams::default()
    };
    let two_ways = [
        data[0],
        Comparison {
            winner: 1,
            loser: 0,
            weight: 1.0,
        },
    ];
    let e = fit_crowd(2, &two_ways, &[0, 0], 1, &mle, &ReliabilityPrior::default()).unwrap_err();
    assert_eq!(e, CrowdError::NoPrior);
    let bad = ReliabilityPrior { a: 0.5, b: 1.0 };
    assert!(fit_crowd(2, &data, &[0], 1, &FitParams::default(), &bad).is_err());
    let e = fit_crowd(
        2,
        &data,
        &[3],
        1,
        &FitParams::default(),
        &ReliabilityPrior::default(),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "comparison #0: annotator 3 is out of range (n_annotators = 1)"
    );
}

/// Small random crowd problems: no nearby point has a higher log-posterior than the returned
/// fit — it is a local maximum of the objective.
#[test]
fn the_fit_is_a_local_maximum_of_the_log_posterior() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..5 {
        let n_items = 6;
        let mut data = Vec::new();
        let mut who = Vec::new();
        for _ in 0..60 {
            let first = rng.random_range(0..n_items);
            let second = (first + rng.random_range(1..n_items)) % n_items;
            let annotator = rng.random_range(0..3);
            let honest = rng.random_bool(if annotator == 2 { 0.1 } else { 0.9 });
            let (winner, loser) = if (first < second) == honest {
                (first, second)
            } else {
                (second, first)
            };
            data.push(Comparison {
                winner,
                loser,
                weight: 1.0,
            });
            who.push(annotator);
        }
        let params = FitParams::default();
        let prior = ReliabilityPrior::default();
        let f = fit_crowd(n_items, &data, &who, 3, &params, &prior).unwrap();
        let eta: Vec<f64> = f.reliability.iter().map(|r| r.eta).collect();
        let objective = |theta: &[f64], eta: &[f64]| {
            let mut v = -params.alpha * theta.iter().map(|t| t * t).sum::<f64>();
            for (c, &k) in data.iter().zip(&who) {
                let q = 1.0 / (1.0 + (theta[c.loser] - theta[c.winner]).exp());
                v += (eta[k] * q + (1.0 - eta[k]) * (1.0 - q)).ln();
            }
            v + eta.iter().map(|e| e.ln()).sum::<f64>()
        };
        let best = objective(&f.fit.scores, &eta);
        for i in 0..n_items {
            for h in [-1e-3, 1e-3] {
                let mut t = f.fit.scores.clone();
                t[i] += h;
                assert!(objective(&t, &eta) <= best + 1e-9);
            }
        }
        for k in 0..3 {
            for h in [-1e-3, 1e-3] {
                let mut e = eta.clone();
                e[k] = (e[k] + h).clamp(1e-9, 1.0);
                let at = objective(&f.fit.scores, &e);
                assert!(at <= best + 1e-9, "{k} {eta:?} {at} {best}");
            }
        }
    }
}

/// The gold case: as the crowd case with more honest answers (the backwards annotator still
/// gives more than half), and an expert's gold file (`examples/data/crowd_gold.jsonl`: the
/// eight neighbours of the true order and three pairs with the task).
const GOLD_CROWD: [(&str, usize, f64); 3] =
    [("ann", 40, 0.05), ("bob", 40, 0.05), ("cy", 100, 0.95)];

fn gold_fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/data/gold_prefs.jsonl")
}

#[test]
fn the_gold_fixture_is_the_generator_output() {
    let mut bytes = Vec::new();
    generate_from(&GOLD_CROWD, 21, "gold_prefs.jsonl")
        .write_jsonl(&mut bytes)
        .unwrap();
    if std::env::var_os("TP2P_REGENERATE").is_some() {
        std::fs::write(gold_fixture(), &bytes).unwrap();
    }
    let on_disk = std::fs::read(gold_fixture()).unwrap();
    assert!(
        on_disk == bytes,
        "examples/data/gold_prefs.jsonl differs from the generator (TP2P_REGENERATE=1 rewrites it)"
    );
}

/// Bradley–Terry misses the task; the gold questions find cy (accuracy far below the others)
/// and, dropped, Bradley–Terry on the rest finds it.
#[test]
fn gold_questions_drop_the_backwards_annotator() {
    use tp2p_bt::{GoldCheck, rank_checked};
    use tp2p_prefs::gold::{GoldAction, GoldPolicy};
    use tp2p_prefs::{Gold, Screen};
    let d = Dataset::read_path(&gold_fixture(), &ReadOptions::default()).unwrap();
    let gold = Gold::read_path(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/data/crowd_gold.jsonl"),
    )
    .unwrap();
    let (params, options) = (FitParams::default(), SummaryOptions::default());
    let bt = rank_with(&d, Model::Bt, &params, &options).unwrap();
    assert_ne!(bt.sigma_max.join(" "), TASK);
    let screen = Screen::new(0.6, GoldPolicy::Drop).unwrap();
    let check = GoldCheck {
        gold: &gold,
        screen: Some(screen),
    };
    let r = rank_checked(&d, Model::Bt, &params, &options, Some(&check)).unwrap();
    let g = |name: &str| {
        let a = r
            .annotators
            .iter()
            .find(|a| a.annotator.as_deref() == Some(name));
        a.unwrap().gold.clone().unwrap()
    };
    assert!(g("cy").accuracy.unwrap() < 0.2, "{:?}", r.annotators);
    assert_eq!(g("cy").action, GoldAction::Dropped);
    for honest in ["ann", "bob"] {
        assert!(g(honest).accuracy.unwrap() > 0.8, "{:?}", r.annotators);
        assert_eq!(g(honest).action, GoldAction::Kept);
    }
    assert_eq!(r.sigma_max.join(" "), TASK, "{:?}", r.summary.top);
    // Scored only: the same fit as without gold.
    let only = GoldCheck {
        gold: &gold,
        screen: None,
    };
    let scored = rank_checked(&d, Model::Bt, &params, &options, Some(&only)).unwrap();
    assert_eq!(scored.fit, bt.fit);
}

/// `--gold-policy weight`: an annotator at 75% gold accuracy below a minimum of 80% counts with
/// weight 2·0.75 − 1 = ½; the fit equals a plain fit of the comparisons weighted by hand.
#[test]
#[allow(clippy::many_single_char_names)] // the words a, b, c of the hand-made case
fn the_weight_policy_scales_an_annotator_s_comparisons() {
    use tp2p_bt::{GoldCheck, rank_checked};
    use tp2p_prefs::gold::{GoldAction, GoldPolicy};
    use tp2p_prefs::{Gold, Screen};
    let w = |s: &str| vec![s.to_owned()];
    let (a, b, c) = (w("a"), w("b"), w("c"));
    let mut gold = DatasetBuilder::new("gold");
    for (p, r) in [(&a, &b), (&b, &c)] {
        let j = NewJudgment {
            preferred: p,
            rejected: r,
            ..NewJudgment::default()
        };
        gold.push(&j).unwrap();
    }
    let gold = Gold::from_dataset(&gold.build().unwrap()).unwrap();
    // Items a = 0, b = 1, c = 2; (winner, loser, annotator).
    let answers = [
        (&a, &b, "ann"),
        (&b, &c, "ann"),
        (&a, &c, "ann"),
        (&a, &b, "bob"),
        (&a, &b, "bob"),
        (&b, &c, "bob"),
        (&c, &b, "bob"),
        (&c, &a, "bob"),
    ];
    let mut builder = DatasetBuilder::new("answers");
    for (p, r, who) in answers {
        let j = NewJudgment {
            preferred: p,
            rejected: r,
            annotator: Some(who),
            ..NewJudgment::default()
        };
        builder.push(&j).unwrap();
    }
    let d = builder.build().unwrap();
    let check = GoldCheck {
        gold: &gold,
        screen: Some(Screen::new(0.8, GoldPolicy::Weight).unwrap()),
    };
    let params = FitParams::default();
    let r = rank_checked(
        &d,
        Model::Bt,
        &params,
        &SummaryOptions::default(),
        Some(&check),
    )
    .unwrap();
    let bob = r
        .annotators
        .iter()
        .find(|x| x.annotator.as_deref() == Some("bob"))
        .unwrap();
    let g = bob.gold.clone().unwrap();
    assert_eq!(
        (g.n, g.accuracy, g.action),
        (4, Some(0.75), GoldAction::Weighted)
    );
    assert!((g.weight - 0.5).abs() < 1e-12);
    let item = |x: &Vec<String>| {
        if *x == a {
            0
        } else if *x == b {
            1
        } else {
            2
        }
    };
    let by_hand: Vec<Comparison> = answers
        .iter()
        .map(|(p, q, who)| Comparison {
            winner: item(p),
            loser: item(q),
            weight: if *who == "bob" { 0.5 } else { 1.0 },
        })
        .collect();
    let reference = tp2p_bt::fit(3, &by_hand, &params).unwrap();
    for (x, y) in r.fit.scores.iter().zip(&reference.scores) {
        assert!(
            (x - y).abs() < 1e-9,
            "{:?} {:?}",
            r.fit.scores,
            reference.scores
        );
    }
    // And it differs from the unweighted fit, so the test can fail.
    let plain = rank_with(&d, Model::Bt, &params, &SummaryOptions::default()).unwrap();
    assert!((plain.fit.scores[2] - r.fit.scores[2]).abs() > 1e-3);
}
