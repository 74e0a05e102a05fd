//! Footprint of the compiled monitor: load the host's task file from flash, step events,
//! shape rewards. Also the symbol `tp2p_monitor_step` that scripts/embedded-check disassembles
//! to prove the hot path has no panic branch.
#![no_std]
#![no_main]

use core::hint::black_box;

use tp2p_embedded_tests::{
    Counter, EVENTS, base_loop, event_mix, exit, hprintln, report_per_event, stack_peak,
};
use tp2p_monitor::{AcceptingWfa, EpisodeEnd, Event, Monitor, Params, RewardShaper, Step, StepError, TaskFile};

static TASK: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/host.wfa"));

/// `Monitor::step`, not inlined, so it can be timed as a call and disassembled by name.
#[unsafe(no_mangle)]
#[inline(never)]
pub fn tp2p_monitor_step(m: &mut Monitor<8>, e: Event) -> Result<Step, StepError> {
    m.step(e)
}

/// The same for a long `sigma_max`, to time a run of advances.
#[unsafe(no_mangle)]
#[inline(never)]
pub fn tp2p_monitor_step_long(m: &mut Monitor<EVENTS>, e: Event) -> Result<Step, StepError> {
    m.step(e)
}

/// What a firmware does per boot and per event: load, step, reward, score.
#[inline(never)]
fn workload() -> u32 {
    let Ok(task) = TaskFile::<8, 8>::load(black_box(TASK)) else {
        return 0;
    };
    let Ok(shaper) = RewardShaper::paper(1.0, 0.1) else {
        return 0;
    };
    let mut m = task.monitor();
    let mut acc = 0.0;
    for &e in task.wfa().sigma_max() {
        if let Ok(s) = tp2p_monitor_step(&mut m, black_box(e)) {
            acc += shaper.reward(0.0, &s, m.len(), EpisodeEnd::Running).total();
        }
    }
    (acc + m.score() + m.log_score()) as u32
}

fn time(c: &Counter, m: &Monitor<8>, events: &[Event], called: bool) -> u32 {
    let mut m = m.clone();
    if called {
        c.count(|| {
            for &e in events {
                let _ = black_box(tp2p_monitor_step(&mut m, e));
            }
        })
    } else {
        c.count(|| {
            for &e in events {
                let _ = black_box(m.step(e));
            }
        })
    }
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let Some(p) = cortex_m::Peripherals::take() else {
        exit(false)
    };
    let c = Counter::start(p.SYST);
    let Ok(task) = TaskFile::<8, 8>::load(black_box(TASK)) else {
        exit(false)
    };
    let m = task.monitor();
    let sigma = task.wfa().sigma_max();
    let n_events = task.wfa().n_events();

    // One buffer, refilled per class, so that the program fits the micro:bit's 16 KiB.
    let mut events = event_mix(sigma, n_events);
    let base = base_loop(&c, black_box(&events));
    report_per_event(
        "monitor mix_inlined",
        time(&c, &m, black_box(&events), false),
        base,
    );
    report_per_event(
        "monitor mix_called",
        time(&c, &m, black_box(&events), true),
        base,
    );
    events = [Event::EPSILON; EVENTS];
    let base = base_loop(&c, black_box(&events));
    report_per_event(
        "monitor epsilon_called",
        time(&c, &m, black_box(&events), true),
        base,
    );
    // Off-task: an event that is never the next one (not in sigma_max at all).
    let Some(off) = task.event("drop_box") else {
        exit(false)
    };
    events = [off; EVENTS];
    let base = base_loop(&c, black_box(&events));
    report_per_event(
        "monitor offtask_called",
        time(&c, &m, black_box(&events), true),
        base,
    );
    // Advances: a sigma_max of EVENTS events, fed in order.
    events = core::array::from_fn(|i| Event::new((i % 4) as u16));
    let Ok(wfa) = AcceptingWfa::<EVENTS>::new(&events, 4, Params::paper()) else {
        exit(false)
    };
    let mut lm = Monitor::new(wfa);
    let base = base_loop(&c, black_box(&events));
    let t = c.count(|| {
        for &e in black_box(&events) {
            let _ = black_box(tp2p_monitor_step_long(&mut lm, e));
        }
    });
    report_per_event("monitor advance_called", t, base);
    let ok = lm.is_done();

    let (r, stack) = stack_peak(workload);
    hprintln!("FOOTPRINT monitor stack={} check={}", stack, r);
    exit(ok && r == 14)
}
