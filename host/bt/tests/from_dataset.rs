//! Datasets into comparisons: a tie is half a win each way, judgments keep their order.

use std::path::{Path, PathBuf};

use tp2p_bt::{Comparison, comparisons};
use tp2p_prefs::{Dataset, Format, ReadOptions};

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/data")
}

#[test]
fn ties_are_half_a_win_each_way() {
    let text = concat!(
        r#"{"preferred": ["x"], "rejected": ["y"], "tie": true}"#,
        "\n",
        r#"{"preferred": ["y"], "rejected": ["x"], "tie": false}"#,
        "\n",
        r#"{"preferred": ["y"], "rejected": ["z"], "tie": null}"#,
        "\n",
    );
    let d = Dataset::read(
        text.as_bytes(),
        "t.jsonl",
        Format::Jsonl,
        &ReadOptions::default(),
    )
    .unwrap();
    let c = |winner, loser, weight| Comparison {
        winner,
        loser,
        weight,
    };
    assert_eq!(
        comparisons(&d),
        [c(0, 1, 0.5), c(1, 0, 0.5), c(1, 0, 1.0), c(1, 2, 1.0)]
    );
}

#[test]
fn warehouse_example_comparisons() {
    let opts = ReadOptions::default();
    let j = Dataset::read_path(&data_dir().join("warehouse_prefs.jsonl"), &opts).unwrap();
    let c = Dataset::read_path(&data_dir().join("warehouse_prefs.csv"), &opts).unwrap();
    assert_eq!(comparisons(&j), comparisons(&c));
    assert_eq!(comparisons(&j).len(), 28);
    // The complete behaviour wins all but one (noisy) of its judgments.
    let full_wins = comparisons(&j).iter().filter(|x| x.winner == 0).count();
    let full_losses = comparisons(&j).iter().filter(|x| x.loser == 0).count();
    assert_eq!((full_wins, full_losses), (8, 1));
}

#[test]
fn paper_example2_top_word_never_loses() {
    let d = Dataset::read_path(
        &data_dir().join("paper_example2.jsonl"),
        &ReadOptions::default(),
    )
    .unwrap();
    assert!(comparisons(&d).iter().all(|c| c.loser != 0));
}
