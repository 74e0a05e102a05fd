//! Footprint baseline: the runtime, semihosting output and the measuring harness, no monitor.
//! The other `fp_*` programs' sizes are reported relative to this one.
#![no_std]
#![no_main]

use tp2p_embedded_tests::{Counter, EVENTS, base_loop, exit, hprintln, stack_peak};
use tp2p_monitor::Event;

#[inline(never)]
fn workload() -> u32 {
    core::hint::black_box(0)
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let Some(p) = cortex_m::Peripherals::take() else {
        exit(false)
    };
    let c = Counter::start(p.SYST);
    let events = core::hint::black_box([Event::EPSILON; EVENTS]);
    let base = base_loop(&c, &events);
    let (_, stack) = stack_peak(workload);
    hprintln!(
        "FOOTPRINT base per_tick_x100={} loop={} stack={}",
        c.per_tick_x100(),
        base,
        stack
    );
    exit(c.per_tick_x100() > 0)
}
