//! Env-steps per second of [`VecWarehouse`] without Python, on 1 and 2 threads.
//!
//! Usage: `cargo run --release -p tp2p-python --example vector_speed [NUM_ENVS] [STEPS]`.
//! Uniformly random actions (a seeded `ChaCha8Rng`), `NEXT_STEP` autoreset, best of 3 runs.

use std::io::Write as _;
use std::time::Instant;

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use tp2p_learn::vector::{VecWarehouse, VectorError};
use tp2p_warehouse::Config;

fn rate(num_envs: usize, steps: usize, threads: usize) -> Result<f64, VectorError> {
    let mut v =
        VecWarehouse::new(num_envs, Config::default(), None, 6, None)?.with_threads(threads);
    v.reset(0);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let actions: Vec<Vec<i64>> = (0..steps)
        .map(|_| {
            (0..num_envs)
                .map(|_| i64::from(rng.next_u32() % 6))
                .collect()
        })
        .collect();
    let t0 = Instant::now();
    for a in &actions {
        std::hint::black_box(v.step(a)?);
    }
    Ok((num_envs * steps) as f64 / t0.elapsed().as_secs_f64())
}

fn main() -> Result<(), VectorError> {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>().ok());
    let num_envs = args.next().flatten().unwrap_or(1024);
    let steps = args.next().flatten().unwrap_or(300);
    for threads in [1, 2] {
        let mut best = 0.0_f64;
        for _ in 0..3 {
            best = best.max(rate(num_envs, steps, threads)?);
        }
        // A closed pipe (`| head`) ends the report quietly.
        if writeln!(
            std::io::stdout(),
            "{num_envs} envs, {threads} thread(s): {best:.0} env-steps/s"
        )
        .is_err()
        {
            break;
        }
    }
    Ok(())
}
