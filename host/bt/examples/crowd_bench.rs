//! Crowd-BT against Bradley–Terry at 1,000 behaviours, 100,000 judgments and 20 annotators
//! (issue 21's target: the whole process, reading the file included, at most 3× `bt`).
//!
//! Usage: `cargo run --release -p tp2p-bt --example crowd_bench [ITEMS JUDGMENTS ANNOTATORS]`.
//! Writes the dataset (seeded `ChaCha8Rng`: strengths `N(0, 1)`, uniformly random pairs, 17
//! annotators answering by Bradley–Terry, 2 at random, 1 backwards) to a temporary JSON Lines
//! file, then times read + `rank_with` (fit, Laplace, P(best), α-sensitivity) for both models,
//! the best of three interleaved runs each (the machine is shared), and prints the ratio of the
//! wall times and that of the process CPU times (Linux).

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
    // One run: (wall seconds, CPU seconds of the process if known, iterations).
    let run = |model: Model| -> Result<(f64, Option<f64>, usize), Box<dyn std::error::Error>> {
        let (start, cpu) = (Instant::now(), cpu_seconds());
        let dataset = Dataset::read_path(&path, &ReadOptions::default())?;
        let ranking = rank_with(
            &dataset,
            model,
            &FitParams::default(),
            &SummaryOptions::default(),
        )?;
        let used = cpu.zip(cpu_seconds()).map(|(a, b)| b - a);
        Ok((start.elapsed().as_secs_f64(), used, ranking.fit.iterations))
    };
    // Interleaved, best of three each: the load of a shared machine drifts between runs.
    let (mut best, mut best_cpu, mut its) = ([f64::INFINITY; 2], [f64::INFINITY; 2], [0; 2]);
    for _ in 0..3 {
        for (k, model) in [Model::Bt, Model::CrowdBt].into_iter().enumerate() {
            let (wall, cpu, it) = run(model)?;
            best[k] = best[k].min(wall);
            best_cpu[k] = best_cpu[k].min(cpu.unwrap_or(f64::NAN));
            its[k] = it;
        }
    }
    std::fs::remove_file(&path)?;
    let ([bt, crowd], [bt_it, crowd_it]) = (best, its);
    println!(
        "{items} behaviours, {judgments} judgments, {annotators} annotators: bt {bt:.3} s ({bt_it} Newton steps), \
         crowd-bt {crowd:.3} s ({crowd_it} Newton steps and EM maps); ratio {:.2} (target <= 3); \
         CPU time bt {:.2} s, crowd-bt {:.2} s, ratio {:.2}",
        crowd / bt,
        best_cpu[0],
        best_cpu[1],
        best_cpu[1] / best_cpu[0]
    );
    Ok(())
}

/// User + system CPU time of the whole process (all threads) from `/proc/self/stat`, in the
/// kernel's `USER_HZ` ticks of 10 ms (Linux; `None` elsewhere): on a shared machine the wall
/// time measures the other users' load as much as the fit.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let mut fields = rest.split_whitespace().skip(11);
    let utime: f64 = fields.next()?.parse().ok()?;
    let stime: f64 = fields.next()?.parse().ok()?;
    Some((utime + stime) / 100.0)
}
