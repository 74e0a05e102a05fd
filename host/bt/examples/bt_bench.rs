//! Times `tp2p_bt::fit` on a comparison file (used by `bench/bt_vs_choix.py`).
//!
//! Usage: `bt_bench FILE METHOD ALPHA TOL [REPEAT]`. `FILE` has `n_items` on the first line and
//! one `winner loser` pair per following line. Prints one JSON object: the best wall time of the
//! fit over `REPEAT` runs (reading the file is not timed) and the fitted scores.

use std::time::Instant;

use tp2p_bt::{Comparison, FitParams, Method, fit};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 5 {
        return Err("usage: bt_bench FILE METHOD ALPHA TOL [REPEAT]".into());
    }
    let path = &args[1];
    let method: Method = args[2].parse()?;
    let alpha: f64 = args[3].parse().map_err(|e| format!("ALPHA: {e}"))?;
    let tol: f64 = args[4].parse().map_err(|e| format!("TOL: {e}"))?;
    let repeat: usize = args
        .get(5)
        .map_or(Ok(1), |s| s.parse())
        .map_err(|e| format!("REPEAT: {e}"))?;
    let text = std::fs::read_to_string(path).map_err(|e| format!("reading {path}: {e}"))?;
    let mut lines = text.lines().enumerate();
    let n_items: usize = lines
        .next()
        .ok_or("empty file")?
        .1
        .trim()
        .parse()
        .map_err(|e| format!("line 1: n_items: {e}"))?;
    let mut comparisons = Vec::new();
    for (no, line) in lines {
        let mut it = line.split_whitespace();
        let (Some(w), Some(l)) = (it.next(), it.next()) else {
            continue;
        };
        comparisons.push(Comparison {
            winner: w.parse().map_err(|e| format!("line {}: {e}", no + 1))?,
            loser: l.parse().map_err(|e| format!("line {}: {e}", no + 1))?,
            weight: 1.0,
        });
    }
    let params = FitParams::new(method, alpha, tol, 100_000)?;
    let mut best = f64::INFINITY;
    let mut result = None;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let f = fit(n_items, &comparisons, &params)?;
        best = best.min(start.elapsed().as_secs_f64());
        result = Some(f);
    }
    let f = result.ok_or("no run")?;
    println!(
        "{}",
        serde_json::json!({
            "seconds": best,
            "iterations": f.iterations,
            "termination": f.termination,
            "n_items": n_items,
            "n_comparisons": comparisons.len(),
            "scores": f.scores,
        })
    );
    Ok(())
}
