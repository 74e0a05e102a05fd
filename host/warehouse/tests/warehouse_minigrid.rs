//! Cross-check of `tp2p_warehouse` against the real Minigrid 3.2 library.
//!
//! `host/warehouse/tests/minigrid/traces.py` replays action traces in the Python reference
//! (`host/warehouse/tests/minigrid/warehouse_minigrid.py`, on `minigrid==3.2.0`) and records, after every
//! action, the 147 observation bytes, the direction, the reward bits, terminated, truncated and
//! the ground-truth stage. This test replays the same actions in Rust and compares every field,
//! failing at the first mismatch with the trace, seed, step and field. It also checks that
//! `Warehouse::from_config_seed` draws the layout Minigrid drew for that seed.
//!
//! By default it reads the committed fixture `host/warehouse/tests/minigrid/traces.jsonl`; `.ci/run`
//! regenerates that fixture from live Minigrid (it must come out byte-identical) and also runs
//! this test on a larger fresh set through `TP2P_MINIGRID_TRACES=path`.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::Deserialize;
use tp2p_warehouse::{
    Action, Color, Config, Dir, Layout, Observation, Pos, State, Warehouse, WrongPickup,
};

#[derive(Deserialize)]
struct TraceConfig {
    width: u8,
    height: u8,
    max_steps: u32,
    wrong_pickup: String,
    n_actions: u8,
}

#[derive(Deserialize)]
struct TraceLayout {
    door_y: u8,
    key: [u8; 2],
    #[serde(rename = "box")]
    box_pos: [u8; 2],
    agent: [u8; 2],
    dir: u8,
}

/// `[image hex, direction]` after reset; steps add `reward bits, terminated, truncated, stage`.
type ObsRec = (String, u8);
type StepRec = (String, u8, u64, bool, bool, u8);

#[derive(Deserialize)]
struct Trace {
    name: String,
    seed: u64,
    config: TraceConfig,
    layout: TraceLayout,
    reset: ObsRec,
    actions: Vec<u8>,
    steps: Vec<StepRec>,
}

fn traces_path() -> PathBuf {
    std::env::var_os("TP2P_MINIGRID_TRACES").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/minigrid/traces.jsonl"),
        PathBuf::from,
    )
}

fn hex(obs: &Observation) -> String {
    obs.image
        .iter()
        .fold(String::with_capacity(294), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

/// The 7×7 view as rows of `object/colour/state` triples, for failure messages.
fn picture(hex: &str) -> String {
    let bytes: Vec<u8> = (0..hex.len() / 2)
        .filter_map(|k| u8::from_str_radix(hex.get(2 * k..2 * k + 2)?, 16).ok())
        .collect();
    let mut out = String::new();
    for j in 0..7 {
        for i in 0..7 {
            let k = (i * 7 + j) * 3;
            if let Some(&[o, c, st]) = bytes.get(k..k + 3) {
                let _ = write!(out, " {o}{c}{st}");
            }
        }
        out.push('\n');
    }
    out
}

fn config(t: &Trace) -> Config {
    let wrong_pickup = match t.config.wrong_pickup.as_str() {
        "terminate" => WrongPickup::Terminate,
        "continue" => WrongPickup::Continue,
        other => panic!("{}: unknown wrong_pickup {other:?}", t.name),
    };
    Config {
        width: t.config.width,
        height: t.config.height,
        max_steps: t.config.max_steps,
        wrong_pickup,
        key_color: Color::Yellow,
        box_color: Color::Purple,
    }
}

fn layout(t: &Trace) -> Layout {
    let pos = |p: [u8; 2]| Pos::new(p[0], p[1]);
    Layout {
        door_y: t.layout.door_y,
        key: pos(t.layout.key),
        box_pos: pos(t.layout.box_pos),
        agent: pos(t.layout.agent),
        dir: Dir::from_index(t.layout.dir),
    }
}

/// Replays one trace; `Err` describes the first mismatch.
fn check(t: &Trace) -> Result<usize, String> {
    let cfg = config(t);
    let seeded = Warehouse::from_config_seed(cfg.clone(), t.seed).map_err(|e| e.to_string())?;
    let want = layout(t);
    if *seeded.layout() != want {
        return Err(format!(
            "layout from seed: rust {:?}, minigrid {want:?}",
            seeded.layout()
        ));
    }
    let wh = Warehouse::new(cfg, want).map_err(|e| e.to_string())?;
    let mut s: State = wh.reset();
    let obs = wh.observe(&s);
    if hex(&obs) != t.reset.0 || obs.direction.index() != t.reset.1 {
        return Err(format!(
            "reset observation\nrust:\n{}minigrid:\n{}{}",
            picture(&hex(&obs)),
            picture(&t.reset.0),
            wh.render(&s)
        ));
    }
    if t.actions.len() != t.steps.len() {
        return Err(format!(
            "{} actions but {} steps",
            t.actions.len(),
            t.steps.len()
        ));
    }
    for (k, (&a, rec)) in t.actions.iter().zip(&t.steps).enumerate() {
        let action = Action::from_index(a).ok_or(format!("step {k}: bad action {a}"))?;
        if a >= t.config.n_actions {
            return Err(format!("step {k}: action {a} outside n_actions"));
        }
        let prev = s;
        let tr = wh.step(&s, action);
        s = tr.state;
        let obs = wh.observe(&s);
        let got = hex(&obs);
        let (img, dir, reward_bits, terminated, truncated, stage) = rec;
        let at = || {
            format!(
                "step {} (action {action}) from\n{}\nto\n{}",
                k + 1,
                wh.render(&prev),
                wh.render(&s)
            )
        };
        if got != *img {
            return Err(format!(
                "observation image at {}\nrust:\n{}minigrid:\n{}",
                at(),
                picture(&got),
                picture(img)
            ));
        }
        let fields = [
            (
                "direction",
                u64::from(obs.direction.index()),
                u64::from(*dir),
            ),
            ("reward bits", tr.reward.to_bits(), *reward_bits),
            (
                "terminated",
                u64::from(tr.terminated),
                u64::from(*terminated),
            ),
            ("truncated", u64::from(tr.truncated), u64::from(*truncated)),
            ("stage", u64::from(wh.stage(&s)), u64::from(*stage)),
        ];
        for (field, rust, minigrid) in fields {
            if rust != minigrid {
                return Err(format!(
                    "{field}: rust {rust}, minigrid {minigrid} at {}",
                    at()
                ));
            }
        }
    }
    Ok(t.steps.len())
}

#[test]
fn replays_minigrid_traces_step_by_step() {
    let path = traces_path();
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let (mut traces, mut steps, mut kinds) = (0, 0, std::collections::BTreeMap::new());
    for (line, raw) in text.lines().enumerate() {
        let t: Trace = serde_json::from_str(raw)
            .unwrap_or_else(|e| panic!("{}:{}: {e}", path.display(), line + 1));
        match check(&t) {
            Ok(n) => steps += n,
            Err(e) => panic!(
                "{}:{}: trace {} (seed {}): {e}",
                path.display(),
                line + 1,
                t.name,
                t.seed
            ),
        }
        traces += 1;
        let kind = t.name.split(':').take(2).collect::<Vec<_>>().join(":");
        *kinds.entry(kind).or_insert(0) += 1;
    }
    eprintln!(
        "{traces} traces, {steps} steps agree with Minigrid ({})",
        path.display()
    );
    // The fixture must exercise every rule, not just exist.
    assert!(
        traces >= 40 && steps >= 1500,
        "{traces} traces, {steps} steps"
    );
    for kind in [
        "solve",
        "noisy-solve",
        "walk",
        "random",
        "rule:locked-door-without-key",
        "rule:drop-onto-door",
        "rule:reclose-and-no-relock",
        "rule:toggle-box",
        "rule:pickup-while-carrying",
        "rule:wrong-pickup-continue",
        "rule:walls",
        "rule:truncation",
        "rule:done-until-truncation",
        "rule:regress",
    ] {
        let n = kinds
            .iter()
            .filter(|(k, _)| k.as_str() == kind || k.starts_with(&format!("{kind}:")))
            .map(|(_, n)| n)
            .sum::<i32>();
        assert!(n > 0, "no `{kind}` trace in {}", path.display());
    }
}
