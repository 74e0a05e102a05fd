//! The smallest firmware that runs a tp2p task monitor.
//!
//! The task file was compiled on the host (`tp2p compile ... -o task.wfa`) and sits in flash;
//! it is loaded once at boot, without a heap. A (simulated) sensor reports a level-triggered
//! label every tick; `EdgeTrigger` turns it into events, the monitor scores them and the
//! reward shaper (Def. 4.7) turns each step into a reward. Output goes through semihosting.
#![no_std]
#![no_main]

// Links cortex-m's critical-section implementation, which semihosting output needs.
use cortex_m as _;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use tp2p_monitor::{EdgeTrigger, EpisodeEnd, Event, RewardShaper, StepKind, TaskFile};

/// `tp2p compile --sequence pickup_box,open_door --events pickup_ball,drop_box -o task.wfa`
static TASK: &[u8] = include_bytes!("../task.wfa");

/// What the sensor sees, tick by tick: a label holds for several ticks (level-triggered).
const SENSOR: [Option<&str>; 12] = [
    None,
    Some("pickup_ball"), // a distraction: off-task
    Some("pickup_ball"),
    None,
    Some("pickup_box"), // progress 1/2
    Some("pickup_box"),
    Some("pickup_box"),
    None,
    None,
    Some("open_door"), // progress 2/2: done
    Some("open_door"),
    None,
];

#[entry]
fn main() -> ! {
    // Capacity in the type: up to 16 events in sigma_max and 16 names. Loading checks the
    // file completely; a bad file is an error, never a panic.
    let task: TaskFile<'_, 16, 16> = match TaskFile::load(TASK) {
        Ok(task) => task,
        Err(e) => {
            hprintln!("bad task file: {}", e);
            exit(false)
        }
    };
    let Ok(shaper) = RewardShaper::paper(1.0, 0.1) else {
        exit(false)
    };
    let mut monitor = task.monitor();
    let mut edges = EdgeTrigger::new();
    let mut total = 0.0;

    for (tick, label) in SENSOR.iter().enumerate() {
        // A real firmware reads its sensor or classifier here.
        let level = label
            .and_then(|name| task.event(name))
            .unwrap_or(Event::EPSILON);
        let event = edges.filter(level);
        let step = match monitor.step(event) {
            Ok(step) => step,
            Err(e) => {
                hprintln!("tick {}: {}", tick, e);
                continue;
            }
        };
        let reward = shaper.reward(0.0, &step, monitor.len(), EpisodeEnd::Running);
        total += reward.total();
        if step.kind != StepKind::Epsilon {
            hprintln!(
                "tick {:2}: {:<11} {:?}, progress {}/{}, reward {:+.2}",
                tick,
                task.name(event).unwrap_or("?"),
                step.kind,
                monitor.progress(),
                monitor.len(),
                reward.total()
            );
        }
    }
    hprintln!(
        "done: {}, score {:.4} (max {:.4}), total reward {:+.2}",
        monitor.is_done(),
        monitor.score(),
        monitor.wfa().max_score(),
        total
    );
    exit(monitor.is_done())
}

fn exit(ok: bool) -> ! {
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    exit(false)
}
