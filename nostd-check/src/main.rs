//! Freestanding proof that tp2p-monitor needs neither std nor alloc.
#![no_std]
#![no_main]
// Our own mem* below must not be turned back into calls to themselves.
#![no_builtins]

use core::hint::black_box;
use tp2p_monitor::{EpisodeEnd, Event, RewardShaper, StepKind, TaskFile};

/// The paper's Example 2 task file (docs/format.md, golden bytes).
static TASK: &[u8] = include_bytes!("../../docs/example2.wfa");

fn check() -> bool {
    let Ok(task) = TaskFile::<8, 8>::load(black_box(TASK)) else {
        return false;
    };
    let (Some(pickup_box), Some(open_door)) = (task.event("pickup_box"), task.event("open_door"))
    else {
        return false;
    };
    let Ok(shaper) = RewardShaper::paper(1.0, 0.1) else {
        return false;
    };
    let mut m = task.monitor();
    let mut total = 0.0;
    for e in [pickup_box, pickup_box, Event::EPSILON, open_door] {
        match m.step(black_box(e)) {
            Ok(step) => total += shaper.reward(0.0, &step, m.len(), EpisodeEnd::Running).total(),
            Err(_) => return false,
        }
    }
    let mut buf = [0u8; 64];
    let stored_ok = task.store(&mut buf).map(|b| *b == *TASK).unwrap_or(false);
    m.is_done()
        && m.score() == 1.171875
        && m.last() == Some(StepKind::Advanced)
        && (total - 1.9).abs() < 1e-12
        && task.wfa().max_score() == 1.5625
        && stored_ok
}

fn exit(code: i32) -> ! {
    // Panic safety / soundness: exit_group(2) takes one integer and never returns.
    #[allow(unsafe_code)]
    unsafe {
        core::arch::asm!("syscall", in("rax") 231, in("rdi") code, options(noreturn, nostack));
    }
}

// The kernel enters _start with a 16-byte aligned stack and no return address; realign as
// for a call before running Rust code (SSE spills need the ABI alignment).
core::arch::global_asm!(
    ".globl _start",
    "_start:",
    "xor ebp, ebp",
    "and rsp, -16",
    "call {entry}",
    "ud2",
    entry = sym entry,
);

extern "C" fn entry() -> ! {
    exit(if check() { 0 } else { 1 })
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    exit(101)
}

// The C memory routines that core expects from the platform; a freestanding binary has no libc.
// Byte loops are enough here; `no_builtins` keeps LLVM from recognising them as memcpy/memset.
#[allow(unsafe_code)]
mod mem {
    #[unsafe(no_mangle)]
    unsafe extern "C" fn memcpy(dst: *mut u8, src: *const u8, n: usize) -> *mut u8 {
        let mut i = 0;
        while i < n {
            // SAFETY: the caller guarantees both ranges are valid for n bytes.
            unsafe { *dst.add(i) = *src.add(i) };
            i += 1;
        }
        dst
    }

    #[unsafe(no_mangle)]
    unsafe extern "C" fn memmove(dst: *mut u8, src: *const u8, n: usize) -> *mut u8 {
        if (dst as usize) <= (src as usize) {
            // SAFETY: forward copy is correct when dst starts at or before src.
            return unsafe { memcpy(dst, src, n) };
        }
        let mut i = n;
        while i > 0 {
            i -= 1;
            // SAFETY: as memcpy; copying backwards handles the overlap.
            unsafe { *dst.add(i) = *src.add(i) };
        }
        dst
    }

    #[unsafe(no_mangle)]
    unsafe extern "C" fn memset(dst: *mut u8, c: i32, n: usize) -> *mut u8 {
        let mut i = 0;
        while i < n {
            // SAFETY: the caller guarantees dst is valid for n bytes; C truncates c to a byte.
            unsafe { *dst.add(i) = c as u8 };
            i += 1;
        }
        dst
    }

    #[unsafe(no_mangle)]
    unsafe extern "C" fn memcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
        let mut i = 0;
        while i < n {
            // SAFETY: the caller guarantees both ranges are valid for n bytes.
            let (x, y) = unsafe { (*a.add(i), *b.add(i)) };
            if x != y {
                return i32::from(x) - i32::from(y);
            }
            i += 1;
        }
        0
    }

    #[unsafe(no_mangle)]
    unsafe extern "C" fn bcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
        // SAFETY: same contract as memcmp.
        unsafe { memcmp(a, b, n) }
    }
}
