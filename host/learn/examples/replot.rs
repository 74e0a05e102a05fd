//! Redraws a study's figure from its `study.json` (after a change to the figure, without
//! training again): `cargo run --release -p tp2p-learn --example replot -- DIR/study.json OUT.svg`.

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(json), Some(svg)) = (args.next(), args.next()) else {
        return Err("usage: replot STUDY.json OUT.svg".into());
    };
    let study: tp2p_learn::study::Study = serde_json::from_slice(&std::fs::read(&json)?)?;
    tp2p_learn::figure::draw(&study, &PathBuf::from(svg))?;
    Ok(())
}
