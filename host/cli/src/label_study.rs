//! `tp2p label-study`: the strategies against the simulated humans, on the warehouse's
//! candidates (rollouts generated as `tp2p demo` does, one layout per seed) or on the rollouts
//! of a file (`--rollouts`, answered from their `hidden.return`), and on synthetic
//! Bradley–Terry problems of 8 and 20 words (`tp2p_label::study`).

use std::io::Write;
use std::path::Path;

use tp2p_label::rollouts::RolloutSet;
use tp2p_label::study::{Row, Synthetic, Trial, TrialResult, markdown, plot, rows, run_trial};
use tp2p_warehouse::record::Rollout;

use crate::cli::LabelStudyArgs;
use crate::commands::{line, print, print_json};
use crate::exit::Usage;
use tp2p_label::crowd::{CrowdGold, EtaRow, crowd, crowd_markdown, crowd_rows, run_crowd_trial};
use tp2p_label::simulated::{Simulated, SimulatedHuman, answer_rng};
use tp2p_pipeline::rollouts::hidden_returns;
use tp2p_pipeline::{PipelineConfig, behaviours, candidates, true_word};

/// The candidates of `tp2p demo --seed S` (a seeded layout, the default rollouts).
fn warehouse_trial(seed: u64) -> (Trial, Vec<Rollout>) {
    let config = PipelineConfig {
        seed,
        ..PipelineConfig::default()
    };
    let (_, rollouts) = candidates(&config, |_| {});
    let trial = Trial {
        behaviours: behaviours(&rollouts),
        truth: true_word(),
    };
    (trial, rollouts)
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

/// Rows of `--seeds` sessions on the rollouts file at `path` (its name is the rows' problem).
fn file_rows(a: &LabelStudyArgs, path: &Path, max: usize) -> anyhow::Result<Vec<Row>> {
    let set = RolloutSet::read(path)?;
    let returns = set.hidden_returns()?;
    let trial = Trial::from_returns(&path.display().to_string(), &set.behaviours, &returns)?;
    let name = path.file_name().map_or_else(
        || "rollouts".to_owned(),
        |n| n.to_string_lossy().into_owned(),
    );
    let mut table = Vec::new();
    for &preset in &a.humans {
        for &s in &a.strategies {
            let mut results: Vec<TrialResult> = Vec::new();
            for seed in 0..a.seeds {
                let human = SimulatedHuman::preset(preset);
                let mut who = Simulated::new(human, returns.iter().copied(), answer_rng(seed));
                results.push(run_trial(&trial, s, max, a.stop_at, seed, &mut who)?);
            }
            table.extend(rows(&name, preset.name(), s, &a.budgets, &results));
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

/// `--crowd`: per backwards share and strategy, `--seeds` crowd sessions on the warehouse
/// layouts (or the rollouts file), ranked with both models.
fn crowd_study(a: &LabelStudyArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    for &share in &a.crowd {
        if !(0.0..=1.0).contains(&share) {
            return Err(Usage(format!("--crowd {share}: a share must be within 0..1")).into());
        }
    }
    let trials: Vec<(Trial, Vec<(usize, f64)>)> = match &a.rollouts {
        Some(path) => {
            let set = RolloutSet::read(path)?;
            let returns = set.hidden_returns()?;
            let trial =
                Trial::from_returns(&path.display().to_string(), &set.behaviours, &returns)?;
            (0..a.seeds)
                .map(|_| (trial.clone(), returns.clone()))
                .collect()
        }
        None => (0..a.seeds)
            .map(|seed| {
                let (trial, rollouts) = warehouse_trial(seed);
                (trial, hidden_returns(&rollouts))
            })
            .collect(),
    };
    let regime = a.rollouts.as_ref().map_or_else(
        || "warehouse".to_owned(),
        |p| {
            p.file_name().map_or_else(
                || "rollouts".to_owned(),
                |n| n.to_string_lossy().into_owned(),
            )
        },
    );
    let gold = a.gold_rate.map(|rate| CrowdGold {
        rate,
        min_accuracy: a.gold_min,
    });
    if !gold.is_none_or(|g| g.rate > 0.0 && g.rate <= 1.0 && (0.0..=1.0).contains(&g.min_accuracy))
    {
        return Err(
            Usage("--gold-rate must be in (0, 1] and --gold-min in [0, 1]".to_owned()).into(),
        );
    }
    let (mut rows, mut etas) = (Vec::new(), Vec::new());
    for &share in &a.crowd {
        let members = crowd(share);
        for &s in &a.strategies {
            let results = (0..)
                .zip(&trials)
                .map(|(seed, (trial, returns))| {
                    run_crowd_trial(trial, s, &a.budgets, &members, returns, seed, gold)
                })
                .collect::<Result<Vec<_>, _>>()?;
            let (r, e) = crowd_rows(&regime, &members, s, &a.budgets, &results);
            rows.extend(r);
            // The reliabilities do not depend on the strategy's name: keep the first's.
            if etas
                .iter()
                .all(|x: &EtaRow| x.backwards.to_bits() != share.to_bits())
            {
                etas.extend(e);
            }
        }
    }
    if a.json {
        return print_json(
            out,
            &serde_json::json!({ "rows": rows, "reliability": etas }),
        );
    }
    print(out, &crowd_markdown(&rows, &etas, &a.budgets))
}

/// Runs the study and prints the table (or JSON rows); writes the plot if asked.
pub(crate) fn run(
    a: &LabelStudyArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> anyhow::Result<()> {
    if !a.crowd.is_empty() {
        return crowd_study(a, out);
    }
    let max = a.budgets.iter().copied().max().unwrap_or(15);
    let mut table = match &a.rollouts {
        Some(path) => file_rows(a, path, max)?,
        None => warehouse_rows(a, max)?,
    };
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
