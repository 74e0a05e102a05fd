//! Cross-crate tests live in `tests/tests/`. The README's Rust code is compiled here as a doc test.
#![doc = include_str!("../../README.md")]
