//! The two wire payloads, `tp2p.Event` and `tp2p.Progress` (the contract in `docs/ipc.md`).
//!
//! Both are `#[repr(C)]`, host-endian, with no padding, so the Python `ctypes` mirrors in
//! `python/tp2p_ipc.py` and any C reader see the same bytes. The iceoryx2 type names (checked
//! by every service on open) are the contract's, not Rust paths, so a Python or C client opens
//! the same service. The sizes and alignments are asserted at compile time below.

// The ZeroCopySend derive expands to an `unsafe impl`: the promise that the type is
// self-contained, which holds for these plain-integer structs.
#![allow(unsafe_code)]

use core::mem::{align_of, offset_of, size_of};

use iceoryx2::prelude::ZeroCopySend;

/// One event of the task's vocabulary, sent to `tp2p/<task>/events` (24 bytes, align 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("tp2p.Event")]
#[repr(C)]
pub struct Event {
    /// Per-publisher sequence number: 0 for the publisher's first event, +1 per event. The
    /// monitor uses it to detect lost events.
    pub seq: u64,
    /// The sender's clock (monotonic or epoch nanoseconds), passed through to progress.
    pub stamp_ns: u64,
    /// Vocabulary id (the index of the event's name in the task file). ε is never sent.
    pub event: u16,
    /// Zero.
    pub reserved: [u16; 3],
}

/// The monitor's state after one event, published to `tp2p/<task>/progress` (48 bytes,
/// align 8).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("tp2p.Progress")]
#[repr(C)]
pub struct Progress {
    /// Per-monitor sequence number, 0 for the first progress of a monitor instance.
    pub seq: u64,
    /// `seq` of the event that caused this progress.
    pub event_seq: u64,
    /// `stamp_ns` of that event.
    pub stamp_ns: u64,
    /// `ln f(w)` of the events so far: `k ln p + m ln c` (Def. 4.3).
    pub log_score: f64,
    /// The shaping term of the configured reward mode for this step (Def. 4.7 or potential).
    pub reward: f64,
    /// Vocabulary id of the event.
    pub event: u16,
    /// Progress `k`: how many events of `sigma_max` are done.
    pub progress: u16,
    /// `n`, the length of `sigma_max`.
    pub length: u16,
    /// [`flags`] bits.
    pub flags: u16,
}

/// Bits of [`Progress::flags`].
pub mod flags {
    /// The task is done: `k == n`.
    pub const DONE: u16 = 1 << 0;
    /// The event was off-task (a stationary step: the score fell by `ln c`).
    pub const DEVIATED: u16 = 1 << 1;
    /// Events were lost before this one (a gap in the event seq of its publisher).
    pub const GAP: u16 = 1 << 2;
    /// This monitor instance started after a previous one for the task died without
    /// shutting down; its state started over from `k = 0`.
    pub const RESTARTED: u16 = 1 << 3;
    /// Set by the Zenoh bridge (`tp2p bridge`) on the progress it forwards when it started
    /// after a previous bridge for the task died without shutting down (progress published
    /// meanwhile did not reach Zenoh). Never set on the iceoryx2 service itself.
    pub const BRIDGE_RESTARTED: u16 = 1 << 4;
}

/// `N` bytes of `b` from `at` (the offsets below are constants inside the checked sizes).
fn take<const N: usize>(b: &[u8], at: usize) -> [u8; N] {
    let mut a = [0; N];
    a.copy_from_slice(&b[at..at + N]);
    a
}

impl Event {
    /// The wire size, `size_of::<Event>()`.
    pub const SIZE: usize = size_of::<Self>();

    /// An event with `reserved` zeroed.
    pub const fn new(seq: u64, stamp_ns: u64, event: u16) -> Self {
        Self {
            seq,
            stamp_ns,
            event,
            reserved: [0; 3],
        }
    }

    /// The contract's bytes (what iceoryx2 carries; the Zenoh bridge sends them as they are).
    pub fn to_bytes(&self) -> [u8; Self::SIZE] {
        let mut b = [0; Self::SIZE];
        b[0..8].copy_from_slice(&self.seq.to_ne_bytes());
        b[8..16].copy_from_slice(&self.stamp_ns.to_ne_bytes());
        b[16..18].copy_from_slice(&self.event.to_ne_bytes());
        for (i, r) in self.reserved.iter().enumerate() {
            b[18 + 2 * i..20 + 2 * i].copy_from_slice(&r.to_ne_bytes());
        }
        b
    }

    /// Reads [`Event::to_bytes`]' layout; `None` unless `b` is exactly [`Event::SIZE`] long.
    pub fn from_bytes(b: &[u8]) -> Option<Self> {
        (b.len() == Self::SIZE).then(|| Self {
            seq: u64::from_ne_bytes(take(b, 0)),
            stamp_ns: u64::from_ne_bytes(take(b, 8)),
            event: u16::from_ne_bytes(take(b, 16)),
            reserved: [18, 20, 22].map(|i| u16::from_ne_bytes(take(b, i))),
        })
    }
}

impl Progress {
    /// The wire size, `size_of::<Progress>()`.
    pub const SIZE: usize = size_of::<Self>();

    /// The contract's bytes (what iceoryx2 carries; the Zenoh bridge sends them as they are).
    pub fn to_bytes(&self) -> [u8; Self::SIZE] {
        let mut b = [0; Self::SIZE];
        b[0..8].copy_from_slice(&self.seq.to_ne_bytes());
        b[8..16].copy_from_slice(&self.event_seq.to_ne_bytes());
        b[16..24].copy_from_slice(&self.stamp_ns.to_ne_bytes());
        b[24..32].copy_from_slice(&self.log_score.to_ne_bytes());
        b[32..40].copy_from_slice(&self.reward.to_ne_bytes());
        b[40..42].copy_from_slice(&self.event.to_ne_bytes());
        b[42..44].copy_from_slice(&self.progress.to_ne_bytes());
        b[44..46].copy_from_slice(&self.length.to_ne_bytes());
        b[46..48].copy_from_slice(&self.flags.to_ne_bytes());
        b
    }

    /// Reads [`Progress::to_bytes`]' layout; `None` unless `b` is exactly [`Progress::SIZE`]
    /// long.
    pub fn from_bytes(b: &[u8]) -> Option<Self> {
        (b.len() == Self::SIZE).then(|| Self {
            seq: u64::from_ne_bytes(take(b, 0)),
            event_seq: u64::from_ne_bytes(take(b, 8)),
            stamp_ns: u64::from_ne_bytes(take(b, 16)),
            log_score: f64::from_ne_bytes(take(b, 24)),
            reward: f64::from_ne_bytes(take(b, 32)),
            event: u16::from_ne_bytes(take(b, 40)),
            progress: u16::from_ne_bytes(take(b, 42)),
            length: u16::from_ne_bytes(take(b, 44)),
            flags: u16::from_ne_bytes(take(b, 46)),
        })
    }

    /// `exp(log_score)`, the score `f(w)`.
    pub fn score(&self) -> f64 {
        self.log_score.exp()
    }

    /// Whether the task is done.
    pub const fn is_done(&self) -> bool {
        self.flags & flags::DONE != 0
    }

    /// Whether the event was off-task.
    pub const fn deviated(&self) -> bool {
        self.flags & flags::DEVIATED != 0
    }

    /// Whether events were lost before this one.
    pub const fn after_gap(&self) -> bool {
        self.flags & flags::GAP != 0
    }

    /// Whether the monitor restarted after a crash.
    pub const fn restarted(&self) -> bool {
        self.flags & flags::RESTARTED != 0
    }

    /// Whether the Zenoh bridge that forwarded this progress restarted after a crash.
    pub const fn bridge_restarted(&self) -> bool {
        self.flags & flags::BRIDGE_RESTARTED != 0
    }
}

// The contract's layout, checked where it is defined.
const _: () = {
    assert!(size_of::<Event>() == 24 && align_of::<Event>() == 8);
    assert!(offset_of!(Event, seq) == 0);
    assert!(offset_of!(Event, stamp_ns) == 8);
    assert!(offset_of!(Event, event) == 16);
    assert!(offset_of!(Event, reserved) == 18);
    assert!(size_of::<Progress>() == 48 && align_of::<Progress>() == 8);
    assert!(offset_of!(Progress, seq) == 0);
    assert!(offset_of!(Progress, event_seq) == 8);
    assert!(offset_of!(Progress, stamp_ns) == 16);
    assert!(offset_of!(Progress, log_score) == 24);
    assert!(offset_of!(Progress, reward) == 32);
    assert!(offset_of!(Progress, event) == 40);
    assert!(offset_of!(Progress, progress) == 42);
    assert!(offset_of!(Progress, length) == 44);
    assert!(offset_of!(Progress, flags) == 46);
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names_are_the_contract() {
        // SAFETY-free in practice: `type_name` only returns a string; it is `unsafe` because a
        // wrong name would let two incompatible types share a service.
        let (e, p) = unsafe {
            (
                <Event as ZeroCopySend>::type_name(),
                <Progress as ZeroCopySend>::type_name(),
            )
        };
        assert_eq!(e, "tp2p.Event");
        assert_eq!(p, "tp2p.Progress");
    }

    #[test]
    fn bytes_follow_the_offsets_and_round_trip() {
        let e = Event {
            seq: 0x0102_0304_0506_0708,
            stamp_ns: 42,
            event: 0xABCD,
            reserved: [1, 2, 3],
        };
        let b = e.to_bytes();
        assert_eq!(b[offset_of!(Event, event)..][..2], 0xABCDu16.to_ne_bytes());
        assert_eq!(
            b[offset_of!(Event, reserved) + 4..][..2],
            3u16.to_ne_bytes()
        );
        assert_eq!(Event::from_bytes(&b), Some(e));
        assert_eq!(Event::from_bytes(&b[..23]), None);
        let p = Progress {
            seq: 9,
            event_seq: 8,
            stamp_ns: 7,
            log_score: -0.5,
            reward: 1.0,
            event: 3,
            progress: 2,
            length: 5,
            flags: flags::GAP | flags::BRIDGE_RESTARTED,
        };
        let b = p.to_bytes();
        assert_eq!(
            b[offset_of!(Progress, log_score)..][..8],
            (-0.5f64).to_ne_bytes()
        );
        assert_eq!(b[offset_of!(Progress, flags)..][..2], 0x14u16.to_ne_bytes());
        assert_eq!(Progress::from_bytes(&b), Some(p));
        assert_eq!(Progress::from_bytes(&[0; 49]), None);
        assert!(p.bridge_restarted() && !p.restarted());
    }

    #[test]
    fn flag_helpers_read_their_bit() {
        let p = Progress {
            flags: flags::DONE | flags::RESTARTED,
            ..Progress::default()
        };
        assert!(p.is_done() && p.restarted() && !p.deviated() && !p.after_gap());
    }
}
