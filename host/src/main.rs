//! The `tp2p` command-line tool.

fn main() {}
