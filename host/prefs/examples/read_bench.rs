//! The dataset reader (hand visitors + byte scanner, `jsonl.rs`/`jsonl/fast.rs`) against the
//! derived record types ([`tp2p_prefs::Record`] through `serde_path_to_error`, then
//! [`tp2p_prefs::Record::check`] and a [`tp2p_prefs::DatasetBuilder`]) on the same 100,000 judgment lines, in one run.
//! Prints the best of 5 of each and the ratio (issue 21: keep whichever is faster).
//!
//! `cargo run --release -p tp2p-prefs --example read_bench`

use std::fmt::Write as _;
use std::io::Cursor;
use std::time::{Duration, Instant};

use tp2p_prefs::{Dataset, DatasetBuilder, Format, NewJudgment, ReadOptions, Record};

const LINES: usize = 100_000;
const EVENTS: [&str; 6] = [
    "pickup_key",
    "open_door",
    "close_door",
    "drop_key",
    "pickup_box",
    "toggle",
];

/// Deterministic lines (xorshift; the bench needs no seeded-stream guarantee), with every
/// optional field, as `tp2p label` writes them.
fn lines() -> String {
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move |n: u64| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        usize::try_from(x % n).unwrap_or(0)
    };
    let mut out = String::new();
    for i in 0..LINES {
        let a: Vec<&str> = (0..=next(4)).map(|_| EVENTS[next(6)]).collect();
        let mut b: Vec<&str> = (0..=next(4)).map(|_| EVENTS[next(6)]).collect();
        if a == b {
            b.push("toggle");
        }
        let tie = if next(10) == 0 { ",\"tie\":true" } else { "" };
        let (ann, secs) = (next(20), next(30));
        let _ = writeln!(
            out,
            "{{\"preferred\":{a:?},\"rejected\":{b:?}{tie},\"annotator\":\"ann{ann}\",\"time_s\":{secs}.5,\"id\":\"q{i}\"}}"
        );
    }
    out
}

fn reader(text: &str) -> Dataset {
    Dataset::read(
        Cursor::new(text.as_bytes()),
        "bench.jsonl",
        Format::Jsonl,
        &ReadOptions::default(),
    )
    .expect("the lines are valid")
}

fn derived(text: &str) -> Dataset {
    let mut b = DatasetBuilder::new("bench.jsonl");
    for line in text.lines() {
        let de = &mut serde_json::Deserializer::from_str(line);
        let record: Record = serde_path_to_error::deserialize(de).expect("the lines are valid");
        record.check().expect("the lines are valid");
        if let Record::Judgment(j) = &record {
            b.push(&NewJudgment {
                preferred: &j.preferred,
                rejected: &j.rejected,
                tie: j.tie,
                annotator: j.annotator.as_deref(),
                time_s: j.time_s,
                id: j.id.as_deref(),
            })
            .expect("the lines are valid");
        }
    }
    b.build().expect("the lines are valid")
}

fn best(text: &str, f: fn(&str) -> Dataset) -> (Duration, usize) {
    let mut best = Duration::MAX;
    let mut n = 0;
    for _ in 0..5 {
        let t = Instant::now();
        let d = f(text);
        best = best.min(t.elapsed());
        n = d.judgments().len();
    }
    (best, n)
}

fn main() {
    let text = lines();
    let (r, nr) = best(&text, reader);
    let (d, nd) = best(&text, derived);
    assert_eq!(nr, nd, "both read every judgment");
    println!(
        "{LINES} lines ({:.1} MB): reader {:.1} ms, derived + serde_path_to_error {:.1} ms, derived/reader {:.2}x",
        text.len() as f64 / 1e6,
        r.as_secs_f64() * 1e3,
        d.as_secs_f64() * 1e3,
        d.as_secs_f64() / r.as_secs_f64()
    );
}
