//! The bare-metal harness shared by the on-target test and the footprint programs: semihosting
//! exit codes, a panic handler that fails the run, stack painting and SysTick instruction
//! counting under QEMU `-icount shift=0`.
#![no_std]

use core::hint::black_box;

use cortex_m::peripheral::{SYST, syst::SystClkSource};
// Links the critical-section implementation that cortex-m-semihosting needs.
use cortex_m as _;
pub use cortex_m_semihosting::{hprint, hprintln};
use cortex_m_semihosting::debug;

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
    /// Guest instructions per SysTick tick (40 on MPS2's 25 MHz clock), calibrated on start.
    per_tick: u32,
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
        let ticks = Self::elapsed(t0, SYST::get_current());
        let per_tick = if ticks == 0 { 0 } else { (2 * n + ticks / 2) / ticks };
        Self { per_tick }
    }

    /// Instructions per tick found by calibration (0 if SysTick does not run).
    pub const fn per_tick(&self) -> u32 {
        self.per_tick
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
        Self::elapsed(t0, t1) * self.per_tick
    }
}
