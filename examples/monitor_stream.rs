//! A controller-style loop: load a task file, read one label per line from stdin (a step of the
//! robot; an empty line is a step where nothing happened), and print progress and the shaped
//! reward. With `--level`, labels are level-triggered and repeats become ε (`EdgeTrigger`).
//!
//! ```sh
//! cargo run -p tp2p-examples --example monitor_stream -- docs/example2.wfa <<'EOF'
//! pickup_box
//! pickup_box
//!
//! open_door
//! EOF
//! ```

use std::io::BufRead;

use tp2p_monitor::{EdgeTrigger, EpisodeEnd, Event, RewardShaper, TaskFile};

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn core::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: monitor_stream TASK.wfa [--level] < labels")?;
    let level = args.next().as_deref() == Some("--level");
    let bytes = std::fs::read(&path).map_err(|e| format!("{path}: {e}"))?;
    let task: TaskFile = TaskFile::load(&bytes).map_err(|e| format!("{path}: {e}"))?;
    let shaper = RewardShaper::paper(1.0, 0.1)?;
    let mut edge = EdgeTrigger::new();
    let mut monitor = task.monitor();
    let mut total = 0.0;
    for (t, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line?;
        let label = match line.trim() {
            "" => Event::EPSILON,
            name => task.event(name).ok_or_else(|| {
                format!(
                    "step {t}: unknown event {name:?}; known: {:?}",
                    task.vocabulary()
                )
            })?,
        };
        let event = if level { edge.filter(label) } else { label };
        let step = monitor.step(event)?;
        let reward = shaper.reward(0.0, &step, monitor.len(), EpisodeEnd::Running);
        total += reward.total();
        println!(
            "t={t:<4} {:<12} {:<9} progress {}/{}  log-score {:+.4}  reward {:+.2}",
            task.name(event).unwrap_or("ε"),
            format!("{:?}", step.kind),
            monitor.progress(),
            monitor.len(),
            monitor.log_score(),
            reward.total()
        );
        if monitor.is_done() {
            println!("done: return {total:+.2}");
            break;
        }
    }
    Ok(())
}
