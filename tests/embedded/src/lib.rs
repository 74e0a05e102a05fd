//! The bare-metal harness shared by the on-target test and the footprint programs: semihosting
//! exit codes, a panic handler that fails the run, stack painting and SysTick instruction
//! counting under QEMU `-icount shift=0`.
#![no_std]

use core::hint::black_box;

use cortex_m::peripheral::{SYST, syst::SystClkSource};
// Links the critical-section implementation that cortex-m-semihosting needs.
use cortex_m as _;
use cortex_m_semihosting::debug;
pub use cortex_m_semihosting::{hprint, hprintln};

/// Ends the QEMU run: exit status 0 if `ok`, 1 otherwise.
pub fn exit(ok: bool) -> ! {
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    // Only reached without a semihosting host; the runner's timeout ends it then.
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("PANIC: {}", info);
    exit(false)
}

/// Any fault (bad address, stack overflow into the flash) fails the run instead of spinning.
#[cortex_m_rt::exception]
unsafe fn HardFault(_frame: &cortex_m_rt::ExceptionFrame) -> ! {
    hprintln!("HARDFAULT");
    exit(false)
}

const PAINT: u32 = 0xA5A5_5A5A;

unsafe extern "C" {
    /// First byte after .bss/.uninit (cortex-m-rt's link.x): the lowest address the stack may
    /// grow down to.
    static mut __sheap: u32;
}

/// Peak stack (bytes) used by `f`, by stack painting: every word between the end of RAM data
/// and the current stack pointer is set to a pattern, `f` runs, and the lowest overwritten word
/// marks the deepest the stack went. Call a `#[inline(never)]` function so its frame is below
/// the stack pointer read here.
#[inline(never)]
pub fn stack_peak(f: fn() -> u32) -> (u32, usize) {
    let bottom = (&raw mut __sheap) as usize;
    let sp = cortex_m::register::msp::read() as usize;
    // Leave 16 bytes below SP for this function's own spills while calling `f`.
    let top = (sp - 16) & !3;
    #[allow(unsafe_code)]
    // SAFETY: [bottom, top) is free stack: below the live frames and above all statics. The
    // loop uses only registers, so it does not write to the area it paints.
    unsafe {
        core::arch::asm!(
            "2:",
            "cmp {p}, {end}",
            "bhs 3f",
            "str {pat}, [{p}]",
            "adds {p}, #4",
            "b 2b",
            "3:",
            p = inout(reg) bottom => _,
            end = in(reg) top,
            pat = in(reg) PAINT,
            options(nostack),
        );
    }
    let result = black_box(f)();
    let mut lowest = top;
    let mut p = bottom;
    while p < top {
        #[allow(unsafe_code)]
        // SAFETY: an aligned address inside RAM, painted above.
        let w = unsafe { core::ptr::read_volatile(p as *const u32) };
        if w != PAINT {
            lowest = p;
            break;
        }
        p += 4;
    }
    (result, sp - lowest)
}

/// Instruction counting with SysTick under `qemu -icount shift=0`, where one guest instruction
/// advances virtual time by 1 ns. Not cycles on hardware: QEMU has no pipeline, wait states
/// or cache model.
pub struct Counter {
    /// Instructions in the calibration loop and the SysTick ticks it took (40 instructions
    /// per tick on MPS2's 25 MHz SysTick, 62.5 on the micro:bit's 16 MHz).
    cal_insns: u32,
    cal_ticks: u32,
}

impl Counter {
    /// Starts SysTick free-running from the core clock and calibrates it against a loop of a
    /// known number of instructions.
    pub fn start(mut syst: SYST) -> Self {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(0x00FF_FFFF);
        syst.clear_current();
        syst.enable_counter();
        // 2 instructions per iteration (subs, bne): 2^17 instructions in all.
        let n: u32 = 1 << 16;
        let t0 = SYST::get_current();
        #[allow(unsafe_code)]
        // SAFETY: a register-only countdown loop.
        unsafe {
            core::arch::asm!("2:", "subs {n}, #1", "bne 2b", n = inout(reg) n => _, options(nomem, nostack));
        }
        let cal_ticks = Self::elapsed(t0, SYST::get_current());
        Self {
            cal_insns: 2 * n,
            cal_ticks,
        }
    }

    /// Instructions per tick found by calibration, in hundredths (0 if SysTick does not run).
    pub fn per_tick_x100(&self) -> u32 {
        if self.cal_ticks == 0 {
            0
        } else {
            self.cal_insns * 100 / self.cal_ticks
        }
    }

    fn elapsed(t0: u32, t1: u32) -> u32 {
        // SysTick counts down from 0xFF_FFFF and wraps.
        t0.wrapping_sub(t1) & 0x00FF_FFFF
    }

    /// Guest instructions spent in `f` (resolution: one tick).
    #[inline(always)]
    pub fn count(&self, f: impl FnOnce()) -> u32 {
        let t0 = SYST::get_current();
        f();
        let t1 = SYST::get_current();
        let ticks = u64::from(Self::elapsed(t0, t1));
        (ticks * u64::from(self.cal_insns) / u64::from(self.cal_ticks.max(1))) as u32
    }
}

/// Events per timed loop. SysTick resolves 40 instructions on MPS2 (calibrated), so the
/// per-event figures are exact to about 0.04 instruction.
pub const EVENTS: usize = 1024;

/// A deterministic event stream like a robot's: per step 45% ε, 5% the next event of
/// `sigma_max` (while there is one), else an off-task event. `n_events >= 2`.
pub fn event_mix(sigma: &[tp2p_monitor::Event], n_events: u16) -> [tp2p_monitor::Event; EVENTS] {
    use tp2p_monitor::Event;
    let mut out = [Event::EPSILON; EVENTS];
    let mut k = 0usize;
    let mut x: u32 = 0x1234_5678;
    for slot in &mut out {
        // Numerical Recipes' LCG: fixed, so every run and every target sees the same stream.
        x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        let r = (x >> 16) % 100;
        let expected = sigma.get(k).copied();
        *slot = match (r, expected) {
            (0..45, _) => Event::EPSILON,
            (45..50, Some(e)) => {
                k += 1;
                e
            }
            _ => {
                // Any id but the expected one: off-task.
                let skip = expected.map_or(u16::MAX, Event::id);
                let mut id = ((x >> 8) % u32::from(n_events)) as u16;
                if id == skip {
                    id = (id + 1) % n_events;
                }
                Event::new(id)
            }
        };
    }
    out
}

/// Prints `FOOTPRINT <program> <class>=<n>` for scripts/embedded-check to collect (`name` is
/// "<program> <class>"): the instructions per event of `total` over [`EVENTS`] events minus the
/// empty loop's `base`, in hundredths.
pub fn report_per_event(name: &str, total: u32, base: u32) {
    let per = (total.saturating_sub(base) as u64 * 100 + EVENTS as u64 / 2) / EVENTS as u64;
    hprintln!("FOOTPRINT {}={}", name, per);
}

/// The empty timed loop: reads each event as the measured loops do.
#[inline(never)]
pub fn base_loop(c: &Counter, events: &[tp2p_monitor::Event]) -> u32 {
    c.count(|| {
        for &e in events {
            black_box(e);
        }
    })
}

/// Events in the dense footprint programs' alphabet.
pub const DENSE_EVENTS: usize = 4;

/// A dense WFA as a learned one would be: every entry non-zero, rows summing to 1 so that
/// scores neither overflow nor underflow over long runs (soft-float cost depends on operands).
/// Filled in place: the automaton is 16 KiB at 32 states, too big to move around on an MCU.
#[inline(never)]
pub fn fill_dense<const N: usize>(
    d: &mut tp2p_monitor::DenseWfa<f32, N, DENSE_EVENTS>,
) -> Option<()> {
    use tp2p_monitor::Event;
    d.set_initial(0, 1.0).ok()?;
    for e in 0..DENSE_EVENTS {
        for i in 0..N {
            let w = |j: usize| (1 + (i * 7 + j * 3 + e * 5) % 11) as f32;
            let sum: f32 = (0..N).map(w).sum();
            for j in 0..N {
                d.set_transition(Event::new(e as u16), i, j, w(j) / sum)
                    .ok()?;
            }
        }
    }
    for i in 0..N {
        d.set_final(i, 1.0).ok()?;
    }
    Some(())
}

/// One dense step, not inlined, so it is timed as a call.
#[inline(never)]
pub fn dense_step<const N: usize>(
    d: &tp2p_monitor::DenseWfa<f32, N, DENSE_EVENTS>,
    t: &mut nalgebra::RowSVector<f32, N>,
    e: tp2p_monitor::Event,
) -> Result<(), tp2p_monitor::StepError> {
    d.step(t, e)
}

#[inline(never)]
fn dense_workload<const N: usize>() -> u32 {
    let Ok(mut d) = tp2p_monitor::DenseWfa::<f32, N, DENSE_EVENTS>::new(N, DENSE_EVENTS) else {
        return 0;
    };
    if fill_dense(&mut d).is_none() {
        return 0;
    }
    let mut t = d.start();
    for e in [0u16, 1, 2, 3, 0] {
        let _ = dense_step(&d, &mut t, black_box(tp2p_monitor::Event::new(e)));
    }
    (d.weight(&t) * 1000.0) as u32
}

/// The whole dense footprint program for `N` states: peak stack of build + 5 steps, then
/// instructions per event over the event mix and over non-ε events only.
pub fn dense_program<const N: usize>() -> ! {
    use tp2p_monitor::Event;
    let Some(p) = cortex_m::Peripherals::take() else {
        exit(false)
    };
    let c = Counter::start(p.SYST);
    let (w, stack) = stack_peak(dense_workload::<N>);
    // Rows sum to 1 and tf = 1, so every word scores 1.
    hprintln!("FOOTPRINT dense{} stack={} check={}", N, stack, w);
    let Ok(mut d) = tp2p_monitor::DenseWfa::<f32, N, DENSE_EVENTS>::new(N, DENSE_EVENTS) else {
        exit(false)
    };
    if fill_dense(&mut d).is_none() {
        exit(false)
    }
    let sigma: [Event; 3] = [Event::new(0), Event::new(1), Event::new(2)];
    let mut events = event_mix(&sigma, DENSE_EVENTS as u16);
    let mut t = d.start();
    let total = c.count(|| {
        for &e in black_box(&events) {
            let _ = black_box(dense_step(&d, &mut t, e));
        }
    });
    let mut name = heapless_name::<N>("mix_called");
    report_per_event(name.as_str(), total, base_loop(&c, black_box(&events)));
    events = core::array::from_fn(|i| Event::new((i % DENSE_EVENTS) as u16));
    let total = c.count(|| {
        for &e in black_box(&events) {
            let _ = black_box(dense_step(&d, &mut t, e));
        }
    });
    name = heapless_name::<N>("event_called");
    report_per_event(name.as_str(), total, base_loop(&c, black_box(&events)));
    let score = d.weight(&t);
    exit(w >= 999 && w <= 1001 && (score - 1.0).abs() < 1e-3)
}

/// "dense<N> <what>" without a heap.
fn heapless_name<const N: usize>(what: &str) -> Name {
    use core::fmt::Write;
    let mut n = Name::default();
    let _ = write!(n, "dense{} {}", N, what);
    n
}

#[derive(Default)]
struct Name {
    buf: [u8; 32],
    len: usize,
}

impl Name {
    fn as_str(&self) -> &str {
        core::str::from_utf8(&self.buf[..self.len]).unwrap_or("?")
    }
}

impl core::fmt::Write for Name {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let end = self.len + s.len();
        self.buf
            .get_mut(self.len..end)
            .ok_or(core::fmt::Error)?
            .copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}
