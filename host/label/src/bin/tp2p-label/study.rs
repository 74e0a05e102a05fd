//! `tp2p-label study`: the strategies against the simulated humans, on the warehouse's
//! candidates (rollouts generated as `tp2p demo` does, one layout per seed) and on synthetic
//! Bradley–Terry problems of 8 and 20 words.

use std::path::PathBuf;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tp2p_host::pipeline::human::{Preset, SimulatedHuman};
use tp2p_host::pipeline::rollouts::{RolloutConfig, generate};
use tp2p_host::pipeline::true_word;
use tp2p_host::warehouse::Warehouse;
use tp2p_label::Strategy;
use tp2p_label::rollouts::Behaviour;
use tp2p_label::study::{Row, Synthetic, Trial, TrialResult, markdown, plot, rows, run_trial};

use crate::{Failure, Simulated, parse_preset};

#[derive(clap::Args)]
pub(crate) struct StudyArgs {
    /// Warehouse layouts (trials), from seed 0.
    #[arg(long, default_value_t = 200)]
    seeds: u64,
    /// Synthetic problems per size.
    #[arg(long, default_value_t = 500)]
    synthetic: u64,
    /// Synthetic sizes (words).
    #[arg(long, value_delimiter = ',', default_value = "8,20")]
    sizes: Vec<usize>,
    /// Simulated humans on the warehouse.
    #[arg(long, value_delimiter = ',', value_parser = parse_preset, default_value = "oracle,mistake,noisy")]
    humans: Vec<Preset>,
    /// Strategies.
    #[arg(
        long,
        value_delimiter = ',',
        value_enum,
        default_value = "random,top2,infogain,thompson,auto"
    )]
    strategies: Vec<Strategy>,
    /// Budgets reported.
    #[arg(long, value_delimiter = ',', default_value = "3,5,8,10,15,20,30")]
    budgets: Vec<usize>,
    /// `auto`'s P(best) threshold.
    #[arg(long, default_value_t = 0.9)]
    stop_at: f64,
    /// Write the plot here (SVG).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Print the rows as JSON instead of the Markdown table.
    #[arg(long)]
    json: bool,
}

fn warehouse_trial(seed: u64) -> (Trial, Vec<tp2p_host::pipeline::rollouts::Rollout>) {
    let env = Warehouse::from_seed(seed);
    // Streams 1 and 2 of the seed: the session's own stream 0 shares nothing with them.
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    let rollouts = generate(&env, &RolloutConfig::default(), &mut rng);
    let behaviours = rollouts
        .iter()
        .map(|r| Behaviour {
            id: r.id,
            word: r.word.clone(),
            video: None,
        })
        .collect();
    (
        Trial {
            behaviours,
            truth: true_word(),
        },
        rollouts,
    )
}

fn answer_rng(seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(2);
    rng
}

pub(crate) fn run(args: &StudyArgs) -> Result<(), Failure> {
    let max = args.budgets.iter().copied().max().unwrap_or(15);
    let mut table: Vec<Row> = Vec::new();
    let trials: Vec<_> = (0..args.seeds).map(warehouse_trial).collect();
    for &preset in &args.humans {
        for &s in &args.strategies {
            let mut results: Vec<TrialResult> = Vec::new();
            for (seed, (trial, rollouts)) in (0..).zip(&trials) {
                let mut who = Simulated {
                    human: SimulatedHuman::preset(preset),
                    rollouts,
                    rng: answer_rng(seed),
                };
                results.push(run_trial(trial, s, max, args.stop_at, seed, &mut who)?);
            }
            table.extend(rows("warehouse", preset.name(), s, &args.budgets, &results));
        }
    }
    for &n in args.sizes.iter().filter(|_| args.synthetic > 0) {
        for &s in &args.strategies {
            let mut results = Vec::new();
            for seed in 0..args.synthetic {
                let mut problem = Synthetic::new(n, seed);
                let trial = problem.trial();
                results.push(run_trial(&trial, s, max, args.stop_at, seed, &mut problem)?);
            }
            table.extend(rows(&format!("bt-{n}"), "bt", s, &args.budgets, &results));
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&table)?);
    } else {
        print!("{}", markdown(&table, &args.budgets));
    }
    if let Some(path) = &args.svg {
        plot(&table, path)?;
        eprintln!("plot in {}", path.display());
    }
    Ok(())
}
