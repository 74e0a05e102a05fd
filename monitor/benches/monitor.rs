//! Benchmarks: filled in by the monitor issue.
fn main() {}
