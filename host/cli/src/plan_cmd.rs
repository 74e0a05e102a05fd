//! `tp2p plan SYSTEM.json --wfa TASK.wfa`: plan on the product of a JSON graph system (or the
//! built-in warehouse) with a task file and print the report ([`tp2p_plan::report`], human
//! table or `--json`, documented in `docs/plan.md`).

use std::io::Write;
use std::path::Path;

use tp2p_plan::PlanConfig;
use tp2p_plan::graph::GraphSystem;
use tp2p_plan::report::{Names, PlanReport, PlanStatus};
use tp2p_plan::warehouse::WarehouseSystem;
use tp2p_task::read_task;
use tp2p_warehouse::LayoutChoice;

use crate::cli::{PlanArgs, WarehouseArg};
use crate::commands::emit;

/// The search finished: no run follows the task (the report says more).
#[derive(Debug, thiserror::Error)]
#[error(
    "no plan: no run of the system satisfies the {objective} objective ({expanded} product \
     states searched)"
)]
pub struct NoPlan {
    /// The objective's name.
    pub objective: &'static str,
    /// Product states searched.
    pub expanded: usize,
}

/// No run satisfies the objective: the answer, not the input's fault (exit 1).
impl tp2p_fault::Classify for NoPlan {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Run
    }
}

/// The planner's options from the flags; `λ` defaults to `default_cost`.
fn options(a: &PlanArgs, default_cost: f64) -> PlanConfig {
    PlanConfig {
        objective: a.objective,
        step_cost: a.step_cost.unwrap_or(default_cost),
        max_expanded: a.max_expanded,
    }
}

/// Plans for the system file `system_path` and the task file `a.wfa`; `λ` defaults to
/// `max(0, largest reward)`.
fn plan_files(system_path: &Path, a: &PlanArgs) -> anyhow::Result<PlanReport> {
    let system = GraphSystem::read_path(system_path)?;
    let options = options(a, system.max_reward().unwrap_or(0.0).max(0.0));
    report(&system, &system_path.display().to_string(), a, &options)
}

/// Plans for the warehouse (`docs/plan.md`, "The warehouse as a transition system") and the
/// task file `a.wfa`.
fn plan_warehouse(warehouse: WarehouseArg, a: &PlanArgs) -> anyhow::Result<PlanReport> {
    let env = warehouse.layout.build(warehouse.seed);
    let name = match warehouse.layout {
        LayoutChoice::Fixed => "warehouse (fixed layout)".to_owned(),
        LayoutChoice::Seeded => format!("warehouse (layout seed {})", warehouse.seed),
    };
    // Rewards are −1 per step, so λ = 0 makes maximising reward the shortest run.
    report(&WarehouseSystem::new(&env), &name, a, &options(a, 0.0))
}

/// The plan report for `system` (called `name`) and the task file `a.wfa`.
fn report<S: Names>(
    system: &S,
    name: &str,
    a: &PlanArgs,
    options: &PlanConfig,
) -> anyhow::Result<PlanReport> {
    let loaded = read_task(&a.wfa)?;
    let task_name = a.wfa.display().to_string();
    Ok(PlanReport::new(
        system,
        name,
        &loaded.task,
        &task_name,
        options,
    )?)
}

/// `tp2p plan`: prints the report; an unreachable task prints it and then fails with
/// [`NoPlan`] (exit 1), so scripts can tell.
///
/// # Errors
/// File and field errors, [`tp2p_plan::PlanError`] for a budget overrun or an invalid step
/// cost, and [`NoPlan`].
pub(crate) fn run(a: &PlanArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let report = match (&a.system, a.warehouse) {
        (Some(path), None) => plan_files(path, a)?,
        // clap requires one of the two.
        (_, warehouse) => plan_warehouse(
            warehouse.unwrap_or(WarehouseArg {
                layout: LayoutChoice::Fixed,
                seed: 0,
            }),
            a,
        )?,
    };
    emit(out, a.json, &report)?;
    match report.status {
        PlanStatus::Found => Ok(()),
        PlanStatus::Unreachable => Err(NoPlan {
            objective: report.objective.name(),
            expanded: report.expanded,
        }
        .into()),
    }
}
