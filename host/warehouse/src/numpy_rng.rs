//! `NumPy`'s default random generator, bit for bit: `np.random.default_rng(seed)`.
//!
//! Minigrid draws its layouts with `self.np_random.integers(low, high)`, where gymnasium seeds
//! `np_random` as `Generator(PCG64(SeedSequence(seed)))`. Reproducing that stream lets
//! [`Warehouse::from_seed`](super::Warehouse::from_seed) build exactly the layout the Python
//! reference builds for `env.reset(seed=seed)`, so the cross-check needs no layout hand-off.
//!
//! Three pieces, each as `NumPy` 2 implements it (`numpy/random/bit_generator.pyx`,
//! `numpy/random/src/pcg64/pcg64.h`, `numpy/random/src/distributions/distributions.c`):
//! - `SeedSequence` (Melissa O'Neill's `seed_seq` design): the integer seed as 32-bit words,
//!   hash-mixed into a pool of 4 words, then expanded by `generate_state`;
//! - PCG64: a 128-bit LCG with the XSL-RR output, seeded `srandom(state, stream)` from four 64-bit
//!   state words; 32-bit draws use the low half of a 64-bit output first and keep the high half
//!   for the next 32-bit draw;
//! - `Generator.integers(low, high)` (int64, `endpoint=False`): Lemire's multiply-and-reject on
//!   32 bits when `high - low - 1` fits in 32 bits, on 64 bits otherwise, and no draw at all when
//!   the range holds one value.
//!
//! The tests pin outputs printed by `NumPy` 2.4 (`SeedSequence.generate_state`, `random_raw`,
//! `integers`), and the Minigrid cross-check compares whole layouts.

// A bit-level port of C: the truncating and sign-changing casts are the algorithm.
#![allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_possible_wrap
)]

const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;
const POOL_SIZE: usize = 4;
const PCG_MULT: u128 = 0x2360_ED05_1FC6_5DA4_4385_DF64_9FCC_F645;

fn hashmix(value: u32, hash_const: &mut u32) -> u32 {
    let mut v = value ^ *hash_const;
    *hash_const = hash_const.wrapping_mul(MULT_A);
    v = v.wrapping_mul(*hash_const);
    v ^ (v >> XSHIFT)
}

fn mix(x: u32, y: u32) -> u32 {
    let r = MIX_MULT_L
        .wrapping_mul(x)
        .wrapping_sub(MIX_MULT_R.wrapping_mul(y));
    r ^ (r >> XSHIFT)
}

/// `np.random.SeedSequence(seed)` for a non-negative integer seed (no spawn key).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedSequence {
    pool: [u32; POOL_SIZE],
}

impl SeedSequence {
    /// The sequence `NumPy` builds from `seed`.
    pub fn new(seed: u64) -> Self {
        // The integer as little-endian 32-bit words; 0 is one word.
        let lo = (seed & 0xffff_ffff) as u32;
        let hi = (seed >> 32) as u32;
        let entropy: &[u32] = if hi == 0 { &[lo] } else { &[lo, hi] };
        let mut pool = [0u32; POOL_SIZE];
        let mut hash_const = INIT_A;
        for (i, slot) in pool.iter_mut().enumerate() {
            *slot = hashmix(entropy.get(i).copied().unwrap_or(0), &mut hash_const);
        }
        for src in 0..POOL_SIZE {
            for dst in 0..POOL_SIZE {
                if src != dst {
                    let h = hashmix(pool[src], &mut hash_const);
                    pool[dst] = mix(pool[dst], h);
                }
            }
        }
        // Entropy longer than the pool would be mixed in here; a u64 has at most 2 words.
        Self { pool }
    }

    /// `generate_state(N, np.uint64)`: N 64-bit words (two 32-bit words each, low first).
    pub fn generate_state_u64<const N: usize>(&self) -> [u64; N] {
        let mut hash_const = INIT_B;
        let mut next = {
            let mut i = 0usize;
            move || {
                let mut v = self.pool[i % POOL_SIZE] ^ hash_const;
                i += 1;
                hash_const = hash_const.wrapping_mul(MULT_B);
                v = v.wrapping_mul(hash_const);
                v ^ (v >> XSHIFT)
            }
        };
        let mut out = [0u64; N];
        for w in &mut out {
            let lo = u64::from(next());
            let hi = u64::from(next());
            *w = lo | (hi << 32);
        }
        out
    }
}

/// `np.random.Generator(np.random.PCG64(SeedSequence(seed)))`, i.e. `np.random.default_rng(seed)`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NumpyRng {
    state: u128,
    inc: u128,
    /// The high half of the last 64-bit output, kept for the next 32-bit draw.
    spare_u32: Option<u32>,
}

impl NumpyRng {
    /// The generator `np.random.default_rng(seed)` returns (also gymnasium's `np_random` after
    /// `reset(seed=seed)`).
    pub fn new(seed: u64) -> Self {
        let [s0, s1, i0, i1] = SeedSequence::new(seed).generate_state_u64::<4>();
        let initstate = (u128::from(s0) << 64) | u128::from(s1);
        let initseq = (u128::from(i0) << 64) | u128::from(i1);
        let mut rng = Self {
            state: 0,
            inc: (initseq << 1) | 1,
            spare_u32: None,
        };
        rng.step();
        rng.state = rng.state.wrapping_add(initstate);
        rng.step();
        rng
    }

    fn step(&mut self) {
        self.state = self.state.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
    }

    /// One raw 64-bit output (`bit_generator.random_raw()`).
    pub fn next_u64(&mut self) -> u64 {
        self.step();
        let hi = (self.state >> 64) as u64;
        let lo = self.state as u64;
        (hi ^ lo).rotate_right((self.state >> 122) as u32)
    }

    /// One 32-bit output: the low half of a fresh 64-bit output, or the kept high half.
    pub fn next_u32(&mut self) -> u32 {
        if let Some(v) = self.spare_u32.take() {
            return v;
        }
        let next = self.next_u64();
        self.spare_u32 = Some((next >> 32) as u32);
        (next & 0xffff_ffff) as u32
    }

    /// `Generator.integers(low, high)`: uniform in `low..high`. Returns `low` without drawing
    /// when `high <= low + 1` (`NumPy` raises for `high <= low`; callers here never pass that).
    pub fn integers(&mut self, low: i64, high: i64) -> i64 {
        if high <= low {
            return low;
        }
        // Inclusive range width as `NumPy` computes it, in two's complement.
        let rng = high.wrapping_sub(low).wrapping_sub(1) as u64;
        let off = low as u64;
        let v = if rng == 0 {
            0
        } else if rng < 0xffff_ffff {
            u64::from(self.lemire_u32(rng as u32))
        } else if rng == 0xffff_ffff {
            u64::from(self.next_u32())
        } else if rng == u64::MAX {
            self.next_u64()
        } else {
            self.lemire_u64(rng)
        };
        off.wrapping_add(v) as i64
    }

    fn lemire_u32(&mut self, rng: u32) -> u32 {
        let excl = rng + 1;
        let mut m = u64::from(self.next_u32()) * u64::from(excl);
        let mut leftover = (m & 0xffff_ffff) as u32;
        if leftover < excl {
            let threshold = (u32::MAX - rng) % excl;
            while leftover < threshold {
                m = u64::from(self.next_u32()) * u64::from(excl);
                leftover = (m & 0xffff_ffff) as u32;
            }
        }
        (m >> 32) as u32
    }

    fn lemire_u64(&mut self, rng: u64) -> u64 {
        let excl = rng + 1;
        let mut m = u128::from(self.next_u64()) * u128::from(excl);
        let mut leftover = m as u64;
        if leftover < excl {
            let threshold = (u64::MAX - rng) % excl;
            while leftover < threshold {
                m = u128::from(self.next_u64()) * u128::from(excl);
                leftover = m as u64;
            }
        }
        (m >> 64) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Printed by `NumPy` 2.4.6: `SeedSequence(s).generate_state(4, np.uint64)`,
    // `default_rng(s).bit_generator.random_raw(3)`, then on a fresh `default_rng(s)`:
    // eight `integers(1, 5)`, `integers(0, 1_000_000)`, `integers(0, 2**33)`, `integers(7, 8)`,
    // `integers(0, 4)`.
    #[allow(clippy::type_complexity)]
    const NUMPY: [(u64, [u64; 4], [u64; 3], [i64; 8], [i64; 4]); 4] = [
        (
            0,
            [
                0xdb2cd7e7b0f478be,
                0xabf4641a2c71ba49,
                0x20c6ed6d9d7b8d41,
                0x2c4099de223c39d4,
            ],
            [0xa30febcfd9c2825f, 0x4510bdf882d9d721, 0xa7d3da94ecde8b8],
            [4, 3, 3, 2, 2, 1, 1, 1],
            [175267, 7840510707, 7, 3],
        ),
        (
            1,
            [
                0x672d8ee56d6791ff,
                0x8ae19ca14eb1072c,
                0x4915796d1322fc4a,
                0xd0cc2bdcaba049bd,
            ],
            [0x8306bdf37922e4ff, 0xf35196bbc152a866, 0x24e7a4f608ec18cd],
            [2, 3, 4, 4, 1, 1, 4, 4],
            [249228, 3636346507, 7, 1],
        ),
        (
            12345,
            [
                0xb5ae6482a03d837c,
                0xbbe2996ffa1f7a2f,
                0x64e39a9f37158f94,
                0x3ebb0f96a013fd73,
            ],
            [0x3a32b18db2ffc19d, 0x51171315c9e4c4de, 0xcc2024823444efd9],
            [3, 1, 4, 2, 1, 4, 3, 3],
            [988456, 2858849871, 7, 1],
        ),
        (
            (1 << 40) + 7,
            [
                0x0d8672e10e3d1a15,
                0x9aef4ada4ecfa161,
                0x999c1c3b83dba903,
                0x408927dc0dc8a316,
            ],
            [0xd46e9e2034de21aa, 0x415badc99c087675, 0x275ed40f045acb84],
            [1, 4, 3, 2, 1, 1, 3, 3],
            [885188, 4209028578, 7, 2],
        ),
    ];

    #[test]
    fn matches_numpy() {
        for (seed, state, raw, small, big) in NUMPY {
            assert_eq!(
                SeedSequence::new(seed).generate_state_u64::<4>(),
                state,
                "seed {seed}"
            );
            let mut r = NumpyRng::new(seed);
            assert_eq!(
                [r.next_u64(), r.next_u64(), r.next_u64()],
                raw,
                "seed {seed}"
            );
            let mut g = NumpyRng::new(seed);
            let got: Vec<i64> = (0..8).map(|_| g.integers(1, 5)).collect();
            assert_eq!(got, small, "seed {seed}");
            let got = [
                g.integers(0, 1_000_000),
                g.integers(0, 1 << 33),
                g.integers(7, 8),
                g.integers(0, 4),
            ];
            assert_eq!(got, big, "seed {seed}");
        }
    }
}
