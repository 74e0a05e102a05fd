//! `tp2p label-study`: the strategies against the simulated humans, on the warehouse's
//! candidates (rollouts generated as `tp2p demo` does, one layout per seed) and on synthetic
//! Bradley–Terry problems of 8 and 20 words (`tp2p_label::study`).

use std::io::Write;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tp2p_label::rollouts::Behaviour;
use tp2p_label::study::{Row, Synthetic, Trial, TrialResult, markdown, plot, rows, run_trial};
use tp2p_warehouse::Warehouse;
use tp2p_warehouse::record::Rollout;

use crate::cli::LabelStudyArgs;
use crate::commands::{line, print, print_json};
use tp2p_label::simulated::{Simulated, SimulatedHuman, answer_rng};
use tp2p_pipeline::rollouts::{RolloutConfig, generate, hidden_returns};
use tp2p_pipeline::true_word;

fn warehouse_trial(seed: u64) -> (Trial, Vec<Rollout>) {
    let env = Warehouse::from_seed(seed);
    // Stream 1 of the seed: the session's stream 0 and the answers' stream 2 share nothing with it.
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

fn warehouse_rows(a: &LabelStudyArgs, max: usize) -> anyhow::Result<Vec<Row>> {
    let mut table = Vec::new();
    let trials: Vec<_> = (0..a.seeds).map(warehouse_trial).collect();
    for &preset in &a.humans {
        for &s in &a.strategies {
            let mut results: Vec<TrialResult> = Vec::new();
            for (seed, (trial, rollouts)) in (0..).zip(&trials) {
                let mut who = Simulated::new(
                    SimulatedHuman::preset(preset),
                    hidden_returns(rollouts),
                    answer_rng(seed),
                );
                results.push(run_trial(trial, s, max, a.stop_at, seed, &mut who)?);
            }
            table.extend(rows("warehouse", preset.name(), s, &a.budgets, &results));
        }
    }
    Ok(table)
}

fn synthetic_rows(a: &LabelStudyArgs, max: usize) -> anyhow::Result<Vec<Row>> {
    let mut table = Vec::new();
    for &n in a.sizes.iter().filter(|_| a.synthetic > 0) {
        for &s in &a.strategies {
            let mut results = Vec::new();
            for seed in 0..a.synthetic {
                let mut problem = Synthetic::new(n, seed);
                let trial = problem.trial();
                results.push(run_trial(&trial, s, max, a.stop_at, seed, &mut problem)?);
            }
            table.extend(rows(&format!("bt-{n}"), "bt", s, &a.budgets, &results));
        }
    }
    Ok(table)
}

/// Runs the study and prints the table (or JSON rows); writes the plot if asked.
pub(crate) fn run(
    a: &LabelStudyArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> anyhow::Result<()> {
    let max = a.budgets.iter().copied().max().unwrap_or(15);
    let mut table = warehouse_rows(a, max)?;
    table.extend(synthetic_rows(a, max)?);
    if a.json {
        print_json(out, &table)?;
    } else {
        print(out, &markdown(&table, &a.budgets))?;
    }
    if let Some(path) = &a.svg {
        plot(&table, path)?;
        line(err, &format_args!("plot in {}", path.display()))?;
    }
    Ok(())
}
