//! The host writes exactly the bytes the format spec pins, and the monitor reads what the host
//! writes: `tp2p_task` → `docs/example2.wfa` (golden) → `tp2p_monitor::TaskFile`.

#![allow(clippy::float_cmp)] // exact binary fractions

use tp2p_monitor::{DenseWfa, Params, TaskFile};
use tp2p_task::compile;

#[test]
fn host_output_is_the_golden_file() {
    let names = ["pickup_box".to_owned(), "open_door".to_owned()];
    let compiled = compile(&names, &[], Params::paper()).unwrap();
    let bytes = compiled.to_bytes().unwrap();
    let golden =
        std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/example2.wfa")).unwrap();
    assert_eq!(bytes, golden);
}

#[test]
fn firmware_capacity_monitor_agrees_with_the_dense_reference_on_host_output() {
    let names: Vec<String> = [
        "pickup_key",
        "open_door",
        "close_door",
        "drop_key",
        "pickup_box",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    let extra = ["pickup_ball".to_owned(), "drop_box".to_owned()];
    let bytes = compile(&names, &extra, Params::new(1.5, 0.5).unwrap())
        .unwrap()
        .to_bytes()
        .unwrap();
    let task: TaskFile<'_, 8, 8> = TaskFile::load(&bytes).unwrap();
    assert_eq!(task.vocabulary().len(), 7);
    let dense = DenseWfa::<f64, 6, 7>::from_accepting(task.wfa()).unwrap();
    let ev = |n: &str| task.event(n).unwrap();
    let word = [
        ev("pickup_key"),
        ev("pickup_ball"),
        ev("open_door"),
        ev("close_door"),
        ev("drop_box"),
        ev("drop_key"),
        ev("pickup_box"),
        ev("pickup_box"),
    ];
    for len in 0..=word.len() {
        let w = &word[..len];
        assert_eq!(
            task.wfa().score(w).unwrap(),
            dense.score(w).unwrap(),
            "{len}"
        );
    }
    // 5 advances, 3 deviations: 1.5^5 · 0.5^3.
    assert_eq!(task.wfa().score(&word).unwrap(), 1.5f64.powi(5) * 0.125);
}
