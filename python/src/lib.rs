//! # tp2p-python
//!
//! The Rust side of the Python package `tp2p` (`import tp2p`): the task file and monitor of
//! `sigma_max` (the accepting WFA of Def. 4.3), reward shaping (Def. 4.7 and the potential rule),
//! Bradley–Terry inference (Sec. 4.1, the same report as `tp2p infer --json`), and the warehouse
//! case study as a Gymnasium environment, single or batched.
//!
//! The `PyO3` module lives behind the `python` feature, which maturin turns on
//! (`pip install ./python`); without it this crate is the pure-Rust core that the bindings wrap,
//! so `cargo test --workspace` needs no Python:
//!
//! ```
//! use tp2p_warehouse::Config;
//! use tp2p_learn::vector::{IMAGE_LEN, VecWarehouse};
//! let mut envs = VecWarehouse::new(4, Config::default(), None, 6, None)?;
//! let first = envs.reset(0);
//! assert_eq!(first.image.len(), 4 * IMAGE_LEN);
//! let out = envs.step(&[2, 2, 1, 0])?; // forward, forward, right, left
//! assert_eq!(out.reward, [0.0; 4]);
//! # Ok::<(), tp2p_learn::vector::VectorError>(())
//! ```

pub mod render;

#[cfg(feature = "python")]
mod py;
