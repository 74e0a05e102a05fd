//! Golden tests against choix 0.4.1 (fixtures written by `tests/fixtures/choix/generate.py`).

use std::path::{Path, PathBuf};

use serde_json::Value;
use tp2p_bt::{Comparison, FitParams, Method, Termination, fit};

const TOLERANCE: f64 = 1e-6;

fn fixtures() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/choix");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    assert!(
        files.len() >= 10,
        "expected the committed fixtures in {}",
        dir.display()
    );
    files
}

fn check(name: &str, n: usize, comps: &[Comparison], method: Method, alpha: f64, want: &[f64]) {
    let params = FitParams::new(method, alpha, 1e-12, 1_000_000).unwrap();
    let got = fit(n, comps, &params).unwrap();
    assert_eq!(
        got.termination,
        Termination::Converged,
        "{name} {method} alpha={alpha}"
    );
    assert_eq!(got.scores.len(), want.len());
    for (i, (g, w)) in got.scores.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() < TOLERANCE,
            "{name} {method} alpha={alpha} item {i}: tp2p {g} vs choix {w}"
        );
    }
}

#[test]
fn matches_choix_mm_and_opt() {
    let mut checked = 0;
    for path in fixtures() {
        let doc: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let name = doc["name"].as_str().unwrap();
        let n = usize::try_from(doc["n_items"].as_u64().unwrap()).unwrap();
        let comps: Vec<Comparison> = doc["comparisons"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| Comparison {
                winner: usize::try_from(c[0].as_u64().unwrap()).unwrap(),
                loser: usize::try_from(c[1].as_u64().unwrap()).unwrap(),
                weight: 1.0,
            })
            .collect();
        for r in doc["results"].as_array().unwrap() {
            let alpha = r["alpha"].as_f64().unwrap();
            let want: Vec<f64> = r["scores"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            match r["function"].as_str().unwrap() {
                "mm_pairwise" => {
                    check(name, n, &comps, Method::Mm, alpha, &want);
                    if alpha == 0.0 {
                        // The MLE is unique: Newton at alpha = 0 must land on choix's MM answer.
                        check(name, n, &comps, Method::Map, 0.0, &want);
                        checked += 1;
                    }
                }
                "opt_pairwise" => check(name, n, &comps, Method::Map, alpha, &want),
                other => panic!("unknown function {other}"),
            }
            checked += 1;
        }
    }
    assert!(checked >= 50, "only {checked} fixture results checked");
}
