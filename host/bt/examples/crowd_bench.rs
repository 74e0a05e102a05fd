//! Crowd-BT against Bradley–Terry at 1,000 behaviours, 100,000 judgments and 20 annotators
//! (issue 21's target: the whole process, reading the file included, at most 3× `bt`).
//!
//! Usage: `cargo run --release -p tp2p-bt --example crowd_bench [ITEMS JUDGMENTS ANNOTATORS]`.
//! Writes the dataset (seeded `ChaCha8Rng`: strengths `N(0, 1)`, uniformly random pairs, 17
//! annotators answering by Bradley–Terry, 2 at random, 1 backwards) to a temporary JSON Lines
//! file, then times read + `rank_with` (fit, Laplace, P(best), α-sensitivity) for both models,
//! the best of three runs each (the machine is shared), and prints the ratio.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tp2p_bt::{FitParams, Model, SummaryOptions, rank_with};
use tp2p_prefs::{Dataset, DatasetBuilder, NewJudgment, ReadOptions};

fn arg(i: usize, default: usize) -> Result<usize, Box<dyn std::error::Error>> {
    Ok(match std::env::args().nth(i) {
        Some(s) => s.parse()?,
        None => default,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (items, judgments, annotators) = (arg(1, 1000)?, arg(2, 100_000)?, arg(3, 20)?);
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let theta: Vec<f64> = (0..items)
        .map(|_| StandardNormal.sample(&mut rng))
        .collect();
    let words: Vec<Vec<String>> = (0..items).map(|i| vec![format!("w{i}")]).collect();
    let names: Vec<String> = (0..annotators).map(|a| format!("a{a}")).collect();
    let mut builder = DatasetBuilder::new("crowd_bench");
    for _ in 0..judgments {
        let first = rng.random_range(0..items);
        let second = (first + rng.random_range(1..items)) % items;
        let who = rng.random_range(0..annotators);
        let prob = 1.0 / (1.0 + (theta[second] - theta[first]).exp());
        let says_i = match who {
            0 => !rng.random_bool(prob),   // backwards
            1 | 2 => rng.random_bool(0.5), // random
            _ => rng.random_bool(prob),
        };
        let (winner, loser) = if says_i {
            (first, second)
        } else {
            (second, first)
        };
        builder.push(&NewJudgment {
            preferred: &words[winner],
            rejected: &words[loser],
            annotator: Some(&names[who]),
            ..NewJudgment::default()
        })?;
    }
    let path = std::env::temp_dir().join(format!("tp2p_crowd_bench_{}.jsonl", std::process::id()));
    builder
        .build()?
        .write_jsonl(std::io::BufWriter::new(std::fs::File::create(&path)?))?;
    let run = |model: Model| -> Result<(f64, usize), Box<dyn std::error::Error>> {
        let mut best = f64::INFINITY;
        let mut iterations = 0;
        for _ in 0..3 {
            let start = Instant::now();
            let dataset = Dataset::read_path(&path, &ReadOptions::default())?;
            let ranking = rank_with(
                &dataset,
                model,
                &FitParams::default(),
                &SummaryOptions::default(),
            )?;
            best = best.min(start.elapsed().as_secs_f64());
            iterations = ranking.fit.iterations;
        }
        Ok((best, iterations))
    };
    let (bt, bt_it) = run(Model::Bt)?;
    let (crowd, crowd_it) = run(Model::CrowdBt)?;
    std::fs::remove_file(&path)?;
    println!(
        "{items} behaviours, {judgments} judgments, {annotators} annotators: bt {bt:.3} s ({bt_it} Newton steps), \
         crowd-bt {crowd:.3} s ({crowd_it} Newton steps and EM maps); ratio {:.2} (target <= 3)",
        crowd / bt
    );
    Ok(())
}
