//! Cross-crate tests live in `tests/tests/`. The README's Rust code is compiled here as a doc test.
// The README is prose for people, not rustdoc.
#![allow(clippy::doc_markdown)]
#![doc = include_str!("../../README.md")]
