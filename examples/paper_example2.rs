//! Steps the paper's Example 2 through the compiled monitor and the dense WFA side by side.
//!
//! `cargo run --example paper_example2`

use tp2p_monitor::{AcceptingWfa, DenseWfa, EpisodeEnd, Event, Params, RewardShaper, TaskFile};

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn core::error::Error>> {
    let names = ["pickup_box", "open_door"];
    let wfa = AcceptingWfa::new(&[Event::new(0), Event::new(1)], 2, Params::paper())?;
    let task: TaskFile = TaskFile::new(&names, wfa)?;
    let dense = DenseWfa::<f64, 3, 2>::from_accepting(task.wfa())?;
    let shaper = RewardShaper::paper(1.0, 0.1)?;

    let mut m = task.monitor();
    let mut t = dense.start();
    println!("sigma_max = (pickup_box, open_door), p = 1.25, c = 0.75");
    println!(
        "{:<12} {:>9} {:>10} {:>8} {:>7}  dense state",
        "event", "step", "score", "progress", "reward"
    );
    for name in ["pickup_box", "pickup_box", "open_door"] {
        let e = task.event(name).ok_or("unknown event")?;
        let step = m.step(e)?;
        dense.step(&mut t, e)?;
        let r = shaper.reward(0.0, &step, m.len(), EpisodeEnd::Running);
        println!(
            "{name:<12} {:>9} {:>10.6} {:>5}/{} {:>+7.2}  [{:.4}, {:.4}, {:.4}]",
            format!("{:?}", step.kind),
            m.score(),
            m.progress(),
            m.len(),
            r.total(),
            t[0],
            t[1],
            t[2]
        );
    }
    println!(
        "f(pickup_box pickup_box open_door) = {} (paper: 1.171875)",
        m.score()
    );
    println!("f(sigma_max) = p^n = {}", task.wfa().max_score());
    Ok(())
}
