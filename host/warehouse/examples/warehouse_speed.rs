//! Steps per second of the Rust warehouse (used by `bench/warehouse_speed.py`).
//!
//! Usage: `warehouse_speed STEPS SEED [REPEAT]`. Uniformly random actions over the paper's six,
//! a new seeded layout at every episode end (as the reference's `throughput` resets). Two
//! modes: `step_observe` computes the 7×7×3 observation after every step, the same work as
//! Minigrid's `env.step`; `step_only` is what a planner or tabular learner on [`State`] pays.
//! Prints one JSON object with the best rate of each mode over `REPEAT` runs.
//!
//! [`State`]: tp2p_warehouse::State

use std::hint::black_box;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tp2p_warehouse::{Action, Warehouse};

fn run(steps: u64, seed: u64, observe: bool) -> (f64, u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut layout_seed = seed;
    let mut wh = Warehouse::from_seed(layout_seed);
    let mut s = wh.reset();
    let mut episodes = 0;
    let t0 = Instant::now();
    for _ in 0..steps {
        let a = Action::PAPER[rng.random_range(0..Action::PAPER.len())];
        let t = wh.step(&s, a);
        if observe {
            black_box(wh.observe(&t.state));
        }
        s = t.state;
        if t.terminated || t.truncated {
            episodes += 1;
            layout_seed += 1;
            wh = Warehouse::from_seed(layout_seed);
            s = wh.reset();
            if observe {
                black_box(wh.observe(&s));
            }
        }
    }
    (steps as f64 / t0.elapsed().as_secs_f64(), episodes)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err("usage: warehouse_speed STEPS SEED [REPEAT]".into());
    }
    let steps: u64 = args[1].parse().map_err(|e| format!("STEPS: {e}"))?;
    let seed: u64 = args[2].parse().map_err(|e| format!("SEED: {e}"))?;
    let repeat: usize = args
        .get(3)
        .map_or(Ok(3), |s| s.parse())
        .map_err(|e| format!("REPEAT: {e}"))?;
    let best = |observe| {
        (0..repeat.max(1))
            .map(|_| run(steps, seed, observe))
            .fold((0.0f64, 0), |acc, r| if r.0 > acc.0 { r } else { acc })
    };
    let (with_obs, episodes) = best(true);
    let (step_only, _) = best(false);
    println!(
        "{{\"steps\":{steps},\"episodes\":{episodes},\"step_observe_per_s\":{with_obs:.0},\"step_only_per_s\":{step_only:.0}}}"
    );
    Ok(())
}
