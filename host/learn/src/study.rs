//! `tp2p study`: arms × seeds on all cores, the table, the curves and reward-loop flags
//! (the paper's Fig. 4, with ablations).
//!
//! Each run is single-threaded; runs are spread over `threads` worker threads (one per core).
//! A run's log points sit at the same frame counts in every seed (updates are whole), so the
//! figure's mean and band are taken point by point.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::LearnError;
use crate::env::Env;
use crate::ppo::Progress;
use crate::product::{Arm, Product, Task};
use crate::run::{RunReport, RunSpec, run};

/// What to run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudySpec {
    /// The arms.
    pub arms: Vec<Arm>,
    /// Seeds per arm: `0..seeds`.
    pub seeds: u64,
    /// Worker threads.
    pub threads: usize,
    /// Everything else of a run (its `arm` and `seed` are replaced per job).
    pub base: RunSpec,
}

/// What a study reports while it runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StudyEvent {
    /// Job `job` (index into arms × seeds, arm-major) has trained `frames` frames.
    Progress {
        /// The job.
        job: usize,
        /// Its frames so far.
        frames: u64,
    },
    /// Job `job` finished.
    Finished {
        /// The job.
        job: usize,
    },
}

/// One arm over its seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmSummary {
    /// The arm.
    pub arm: Arm,
    /// Seeds run.
    pub seeds: usize,
    /// Evaluation success rate per seed.
    pub success_rates: Vec<f64>,
    /// Their mean.
    pub success_rate: f64,
    /// Frames to 90% training success per seed (`None`: never).
    pub frames_to_90: Vec<Option<u64>>,
    /// Seeds that reached 90% training success.
    pub reached_90: usize,
    /// Mean evaluation environment return.
    pub env_return: f64,
    /// Mean evaluation shaped return.
    pub shaped_return: f64,
    /// Seeds flagged for a reward loop (see [`reward_loop`]).
    pub reward_loops: usize,
    /// Mean training frames per second per run.
    pub frames_per_s: f64,
}

/// A finished study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Study {
    /// What was run.
    pub spec: StudySpec,
    /// `sigma_max` trained on (empty without a task).
    pub sigma_max: Vec<String>,
    /// Per arm.
    pub summary: Vec<ArmSummary>,
    /// Every run, arm-major, with its learning curve.
    pub runs: Vec<RunReport>,
    /// Wall-clock seconds.
    pub wall_s: f64,
}

/// A reward loop: the learner's shaped return rose while the environment's fell. Flagged when,
/// from the log point with the best training environment return to the end, the shaped return
/// rose by more than 0.05 and the environment return fell by more than 0.05.
pub fn reward_loop(log: &[Progress]) -> bool {
    let full: Vec<&Progress> = log.iter().filter(|p| p.window_full).collect();
    let (Some(best), Some(last)) = (
        full.iter()
            .max_by(|a, b| a.env_return.total_cmp(&b.env_return)),
        full.last(),
    ) else {
        return false;
    };
    last.shaped_return - best.shaped_return > 0.05 && best.env_return - last.env_return > 0.05
}

impl StudySpec {
    /// The jobs, arm-major: `(arm, seed)` for every arm and seed `0..seeds`. A study's runs and
    /// its files are in this order, wherever the jobs ran.
    pub fn jobs(&self) -> Vec<(Arm, u64)> {
        self.arms
            .iter()
            .flat_map(|&a| (0..self.seeds).map(move |s| (a, s)))
            .collect()
    }

    /// The run of job `(arm, seed)`: [`StudySpec::base`] with its arm and seed.
    pub fn run_spec(&self, arm: Arm, seed: u64) -> RunSpec {
        RunSpec {
            arm,
            seed,
            ..self.base.clone()
        }
    }

    /// Checks every arm against `env` and `task` ([`Product::new`]) before anything runs.
    ///
    /// # Errors
    /// As [`Product::new`].
    pub fn check<E: Env>(&self, env: &E, task: Option<&Task>) -> Result<(), LearnError> {
        for &arm in &self.arms {
            Product::new(
                env.clone(),
                arm,
                task,
                &self.base.shaping,
                self.base.unknown,
            )?;
        }
        Ok(())
    }
}

/// Runs one job of a study, `(arm, seed)` of `spec` on `env` (what each worker thread of
/// [`run_study`] does, and what a remote worker does for a study spread over machines).
///
/// # Errors
/// As [`run()`].
pub fn run_job<E: Env>(
    env: &E,
    task: Option<&Task>,
    spec: &StudySpec,
    (arm, seed): (Arm, u64),
    progress: impl FnMut(&Progress),
) -> Result<RunReport, LearnError> {
    run(env, task, &spec.run_spec(arm, seed), progress)
}

/// Runs every arm × seed of `spec` on `threads` threads.
///
/// # Errors
/// As [`Product::new`], checked for every arm before anything runs.
pub fn run_study<E: Env + Sync>(
    env: &E,
    task: Option<&Task>,
    spec: &StudySpec,
    on: &(dyn Fn(StudyEvent) + Sync),
) -> Result<Study, LearnError> {
    spec.check(env, task)?;
    let jobs = spec.jobs();
    let start = Instant::now();
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<RunReport, LearnError>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..spec.threads.clamp(1, jobs.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let job = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&arm_seed) = jobs.get(job) else {
                        break;
                    };
                    let r = run_job(env, task, spec, arm_seed, |p| {
                        on(StudyEvent::Progress {
                            job,
                            frames: p.frames,
                        });
                    });
                    on(StudyEvent::Finished { job });
                    if let Some(slot) = results.lock().ok().as_mut().and_then(|v| v.get_mut(job)) {
                        *slot = Some(r);
                    }
                }
            });
        }
    });
    let results = results.into_inner().unwrap_or_default();
    let mut runs = Vec::with_capacity(jobs.len());
    for r in results.into_iter().flatten() {
        runs.push(r?);
    }
    Study::gather(spec, task, runs, start.elapsed().as_secs_f64())
}

/// Gathered runs that are not the study's jobs.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the gathered runs are not the study's jobs: expected {expected}, got {got}")]
pub struct GatherError {
    /// The jobs, `arm/seed` in order.
    pub expected: String,
    /// The runs, `arm/seed` in order.
    pub got: String,
}

impl tp2p_fault::Classify for GatherError {
    fn fault(&self) -> tp2p_fault::Fault {
        // The caller handed in runs that are not the study's: its input, as LearnError::Gather says.
        tp2p_fault::Fault::Input
    }
}

fn job_list(jobs: impl Iterator<Item = (Arm, u64)>) -> String {
    let v: Vec<String> = jobs.map(|(a, s)| format!("{a}/{s}")).collect();
    v.join(", ")
}

impl Study {
    /// The study of `spec` from its runs, gathered from wherever they ran (one per job, in any
    /// order: they are put in [`StudySpec::jobs`] order), with `wall_s` seconds of wall clock.
    ///
    /// # Errors
    /// [`LearnError::Gather`] when the runs are not exactly the jobs.
    pub fn gather(
        spec: &StudySpec,
        task: Option<&Task>,
        mut runs: Vec<RunReport>,
        wall_s: f64,
    ) -> Result<Self, LearnError> {
        let jobs = spec.jobs();
        let index = |r: &RunReport| jobs.iter().position(|&j| j == (r.arm, r.seed));
        runs.sort_by_key(|r| index(r).unwrap_or(usize::MAX));
        let got: Vec<(Arm, u64)> = runs.iter().map(|r| (r.arm, r.seed)).collect();
        if got != jobs {
            return Err(LearnError::Gather(GatherError {
                expected: job_list(jobs.into_iter()),
                got: job_list(got.into_iter()),
            }));
        }
        let summary = spec.arms.iter().map(|&a| summarize(a, &runs)).collect();
        Ok(Self {
            spec: spec.clone(),
            sigma_max: task.map_or_else(Vec::new, |t| {
                t.sigma_max().into_iter().map(str::to_owned).collect()
            }),
            summary,
            runs,
            wall_s,
        })
    }
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = xs.fold((0.0, 0_u32), |(s, n), x| (s + x, n + 1));
    if n == 0 { 0.0 } else { s / f64::from(n) }
}

fn summarize(arm: Arm, runs: &[RunReport]) -> ArmSummary {
    let mine: Vec<&RunReport> = runs.iter().filter(|r| r.arm == arm).collect();
    let frames_to_90: Vec<Option<u64>> = mine.iter().map(|r| r.frames_to_90).collect();
    ArmSummary {
        arm,
        seeds: mine.len(),
        success_rates: mine.iter().map(|r| r.success_rate).collect(),
        success_rate: mean(mine.iter().map(|r| r.success_rate)),
        reached_90: frames_to_90.iter().flatten().count(),
        frames_to_90,
        env_return: mean(mine.iter().map(|r| r.env_return)),
        shaped_return: mean(mine.iter().map(|r| r.shaped_return)),
        reward_loops: mine.iter().filter(|r| reward_loop(&r.log)).count(),
        frames_per_s: mean(mine.iter().map(|r| r.frames_per_s)),
    }
}

impl Study {
    /// The summary as a Markdown table.
    pub fn table(&self) -> String {
        let mut s = String::from(
            "| arm | seeds | reached 90% (train) | frames to 90% per seed | eval success per seed | mean eval success | env return | shaped return | reward loops |\n|---|---|---|---|---|---|---|---|---|\n",
        );
        for a in &self.summary {
            let f90: Vec<String> = a
                .frames_to_90
                .iter()
                .map(|f| f.map_or_else(|| "–".to_owned(), |f| format!("{}k", f / 1000)))
                .collect();
            let succ: Vec<String> = a.success_rates.iter().map(|x| format!("{x:.2}")).collect();
            let _ = writeln!(
                s,
                "| {} | {} | {}/{} | {} | {} | {:.2} | {:.3} | {:.3} | {} |",
                a.arm,
                a.seeds,
                a.reached_90,
                a.seeds,
                f90.join(", "),
                succ.join(", "),
                a.success_rate,
                a.env_return,
                a.shaped_return,
                a.reward_loops
            );
        }
        s
    }
}

/// The files [`write()`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StudyFiles {
    /// One row per logged point.
    pub csv: PathBuf,
    /// The whole study.
    pub json: PathBuf,
    /// The figure.
    pub svg: PathBuf,
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), LearnError> {
    std::fs::write(path, bytes).map_err(|source| LearnError::Write {
        path: path.to_owned(),
        source,
    })
}

/// Writes `study.csv`, `study.json` and `study.svg` into `dir` (created if missing).
///
/// # Errors
/// [`LearnError::Write`], [`LearnError::Figure`].
pub fn write(study: &Study, dir: &Path) -> Result<StudyFiles, LearnError> {
    std::fs::create_dir_all(dir).map_err(|source| LearnError::Write {
        path: dir.to_owned(),
        source,
    })?;
    let files = StudyFiles {
        csv: dir.join("study.csv"),
        json: dir.join("study.json"),
        svg: dir.join("study.svg"),
    };
    let mut csv = String::from(
        "arm,learner,seed,frames,episodes,success,env_return,shaped_return,progress,window_full\n",
    );
    for r in &study.runs {
        for p in &r.log {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{:.4},{:.4},{:.4},{:.3},{}",
                r.arm,
                r.learner.name(),
                r.seed,
                p.frames,
                p.episodes,
                p.success,
                p.env_return,
                p.shaped_return,
                p.progress,
                p.window_full
            );
        }
    }
    write_file(&files.csv, csv.as_bytes())?;
    let json = serde_json::to_vec_pretty(study).map_err(|e| LearnError::Write {
        path: files.json.clone(),
        source: e.into(),
    })?;
    write_file(&files.json, &json)?;
    crate::figure::draw(study, &files.svg)?;
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(env_return: f64, shaped_return: f64) -> Progress {
        Progress {
            frames: 0,
            episodes: 100,
            success: 0.0,
            env_return,
            shaped_return,
            progress: 0.0,
            window_full: true,
        }
    }

    fn report(arm: Arm, seed: u64) -> RunReport {
        RunReport {
            arm,
            learner: crate::Learner::Ppo,
            frames: 10,
            seed,
            success_rate: 0.0,
            env_return: 0.0,
            shaped_return: 0.0,
            eval: crate::Evaluation::default(),
            frames_to_90: None,
            wall_s: 0.0,
            frames_per_s: 0.0,
            sigma_max: Vec::new(),
            log: Vec::new(),
        }
    }

    #[test]
    fn gathered_runs_go_in_job_order_and_must_be_the_jobs() {
        let spec = StudySpec {
            arms: vec![Arm::Plain, Arm::WfaPaper],
            seeds: 2,
            threads: 2,
            base: RunSpec::default(),
        };
        let jobs = spec.jobs();
        assert_eq!(
            jobs,
            [
                (Arm::Plain, 0),
                (Arm::Plain, 1),
                (Arm::WfaPaper, 0),
                (Arm::WfaPaper, 1)
            ]
        );
        // Finished in any order (as remote workers finish): put back in job order.
        let shuffled = [3, 0, 2, 1].map(|i| report(jobs[i].0, jobs[i].1)).to_vec();
        let study = Study::gather(&spec, None, shuffled, 1.0).unwrap();
        let order: Vec<(Arm, u64)> = study.runs.iter().map(|r| (r.arm, r.seed)).collect();
        assert_eq!(order, jobs);
        assert_eq!(study.summary[1].seeds, 2);
        // A job missing, or one run twice: refused, naming both lists.
        let missing = jobs[..3].iter().map(|&(a, s)| report(a, s)).collect();
        let e = Study::gather(&spec, None, missing, 1.0).unwrap_err();
        assert!(
            e.to_string().contains("got plain/0, plain/1, wfa-paper/0"),
            "{e}"
        );
        let twice = [0, 0, 2, 3].map(|i| report(jobs[i].0, jobs[i].1)).to_vec();
        assert!(Study::gather(&spec, None, twice, 1.0).is_err());
    }

    #[test]
    fn a_reward_loop_is_shaping_up_while_the_environment_goes_down() {
        // Farming: the shaped return keeps rising after the environment return peaked.
        assert!(reward_loop(&[p(0.1, 1.0), p(0.5, 2.0), p(0.2, 3.0)]));
        // Learning: both rise.
        assert!(!reward_loop(&[p(0.1, 1.0), p(0.5, 2.0), p(0.9, 3.0)]));
        // Forgetting: both fall; not a loop.
        assert!(!reward_loop(&[p(0.9, 3.0), p(0.2, 1.0)]));
        assert!(!reward_loop(&[]));
    }
}
