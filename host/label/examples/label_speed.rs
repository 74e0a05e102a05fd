//! How long one answer takes in a session (posterior update, P(best), next pair, append to an
//! in-memory file), per strategy, for 50 and 1,000 candidate words. Prints milliseconds.
//!
//! `cargo run --release -p tp2p-label --example label_speed`

use std::time::Instant;

use tp2p_label::session::Answerer;
use tp2p_label::store::Opened;
use tp2p_label::study::Synthetic;
use tp2p_label::{Session, SessionConfig, Strategy};

fn main() {
    println!("| words | strategy | median ms per answer | max ms |");
    println!("|---:|---|---:|---:|");
    for n in [50, 1000] {
        for strategy in Strategy::ALL {
            let mut problem = Synthetic::new(n, 1);
            let trial = problem.trial();
            let config = SessionConfig {
                strategy,
                budget: 40,
                stop_at: 1.0,
                prefetch: 1,
                ..SessionConfig::default()
            };
            let opened = Opened::memory();
            let Ok(mut session) = Session::new(&trial.behaviours, opened, config) else {
                return;
            };
            let mut times = Vec::new();
            let mut q = session.questions("speed", 0.0).into_iter().next();
            for k in 0..40 {
                let Some(question) = q else { break };
                let v = problem.answer(question.left, question.right);
                // One answer as the page sees it: the answer is stored and absorbed, then the
                // next pair is chosen.
                let t0 = Instant::now();
                if session
                    .answer(
                        "speed",
                        question.lease,
                        v,
                        Some("speed"),
                        None,
                        f64::from(k),
                    )
                    .is_err()
                {
                    return;
                }
                q = session.questions("speed", f64::from(k)).into_iter().next();
                times.push(t0.elapsed().as_secs_f64() * 1e3);
            }
            times.sort_by(f64::total_cmp);
            let median = times.get(times.len() / 2).copied().unwrap_or(0.0);
            let max = times.last().copied().unwrap_or(0.0);
            println!("| {n} | {} | {median:.2} | {max:.2} |", strategy.name());
        }
    }
}
