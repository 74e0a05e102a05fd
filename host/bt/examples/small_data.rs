//! How much do 15 judgments say? Simulates the paper's regime and prints, per dataset size, how
//! often the Bradley–Terry MLE exists, how often the default prior's `sigma_max` is the truly
//! best behaviour, and whether the reported P(best) is calibrated against that.
//!
//! `cargo run --release -p tp2p-bt --example small_data [DATASETS]`
//!
//! Model: `n` behaviours with true log-strengths θ ~ N(0, 1); each judgment compares two distinct
//! behaviours drawn uniformly and is answered by the BT model. Seeded, so runs repeat exactly.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tp2p_bt::{Comparison, FitParams, SummaryOptions, check_identifiability, infer};

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let datasets: usize = std::env::args()
        .nth(1)
        .map_or(Ok(1000), |s| s.parse())
        .map_err(|e| format!("DATASETS: {e}"))?;
    let params = FitParams::default();
    let options = SummaryOptions {
        draws: 2000,
        sensitivity: false,
        ..SummaryOptions::default()
    };
    println!(
        "{datasets} datasets per row; default prior ({} alpha = {}); θ ~ N(0, 1)",
        params.method, params.alpha
    );
    println!(
        "{:>10} {:>10} {:>12} {:>16} {:>14} {:>18}",
        "behaviours",
        "judgments",
        "MLE exists",
        "sigma_max right",
        "mean P(best)",
        "P(best)>=0.95 right"
    );
    let mut rng = ChaCha8Rng::seed_from_u64(0x7470_3270);
    for (n, m) in [(8, 15), (20, 15), (8, 60), (20, 60), (20, 200), (20, 1000)] {
        let (mut exists, mut right, mut p_sum, mut confident, mut confident_right) =
            (0usize, 0usize, 0.0, 0usize, 0usize);
        for _ in 0..datasets {
            let theta: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
            let comparisons: Vec<Comparison> = (0..m)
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
                .collect();
            let ident = check_identifiability(n, &comparisons);
            exists += usize::from(ident.has_mle());
            let inf = infer(n, &comparisons, &params, &options)?;
            let best = (0..n)
                .max_by(|&a, &b| theta[a].total_cmp(&theta[b]))
                .unwrap_or(0);
            let ok = inf.summary.top.item == best;
            right += usize::from(ok);
            let p = inf.summary.top.p_best.unwrap_or(f64::NAN);
            p_sum += p;
            if p >= 0.95 {
                confident += 1;
                confident_right += usize::from(ok);
            }
        }
        let pct = |k: usize| 100.0 * k as f64 / datasets as f64;
        let conf = if confident == 0 {
            "(never)".to_owned()
        } else {
            format!(
                "{:.0}% of {confident}",
                100.0 * confident_right as f64 / confident as f64
            )
        };
        println!(
            "{n:>10} {m:>10} {:>11.1}% {:>15.1}% {:>14.3} {conf:>18}",
            pct(exists),
            pct(right),
            p_sum / datasets as f64
        );
    }
    Ok(())
}
