//! The learners learn: on the corridor (reach the left end, then the right end; the position is
//! all the agent sees) the WFA arm must solve held-out starts, which needs the memory the WFA
//! state adds. Quality floors, not timings.

use tp2p_learn::{Arm, Corridor, Learner, RunSpec, Task, run};
use tp2p_monitor::{AcceptingWfa, Event, Params};

fn task() -> Task {
    let wfa = AcceptingWfa::new(&[Event::new(0), Event::new(1)], 2, Params::paper()).unwrap();
    Task::new(vec!["left_end".into(), "right_end".into()], wfa)
}

#[test]
fn ppo_with_the_wfa_solves_the_corridor() {
    let env = Corridor::new(6, 30, 0.0);
    let spec = RunSpec {
        arm: Arm::WfaPaper,
        frames: 40_000,
        eval_layouts: 50,
        log_every: 2048,
        ..RunSpec::default()
    };
    let r = run(&env, Some(&task()), &spec, |_| {}).unwrap();
    assert!(
        r.success_rate >= 0.9,
        "success {} {:?}",
        r.success_rate,
        r.log.last()
    );
    assert!(r.frames_to_90.is_some());
    // The log is ordered and its last point is the budget.
    assert!(r.log.windows(2).all(|w| w[0].frames < w[1].frames));
    assert_eq!(r.log.last().map(|p| p.frames), Some(r.frames));
}

#[test]
fn tabular_q_with_counterfactuals_solves_the_corridor() {
    let env = Corridor::new(6, 30, 0.0);
    let spec = RunSpec {
        arm: Arm::WfaPaper,
        learner: Learner::QCrm,
        frames: 30_000,
        eval_layouts: 50,
        log_every: 5_000,
        ..RunSpec::default()
    };
    let r = run(&env, Some(&task()), &spec, |_| {}).unwrap();
    // ε-greedy evaluation (ε = 0.1) on a 30-step limit: nearly always done.
    assert!(r.success_rate >= 0.8, "success {}", r.success_rate);
}
