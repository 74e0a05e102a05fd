//! The crate graph keeps the method's data flowing one way (README, "Layout"):
//! preferences → ranking → task file → monitor → progress/reward → planner / learner / IPC → CLI.
//! Every dependency between tp2p crates must point to a lower layer, and only the CLI may use the
//! command-line crates.

use std::collections::BTreeMap;
use std::process::Command;

/// Each crate's layer: a crate may depend only on crates of lower layers.
const LAYERS: &[(&str, u32)] = &[
    ("tp2p-fault", 0),
    ("tp2p-monitor", 1),
    ("tp2p-prefs", 1),
    ("tp2p-rollout", 1),
    ("tp2p-warehouse", 2),
    ("tp2p-bt", 2),
    ("tp2p-task", 2),
    ("tp2p-plan", 3),
    ("tp2p-ipc", 3),
    ("tp2p-bridge", 4),
    ("tp2p-learn", 4),
    ("tp2p-label", 4),
    ("tp2p-pipeline", 5),
    ("tp2p-python", 6),
    ("tp2p-cli", 7),
    ("tp2p-examples", 8),
    ("tp2p-tests", 8),
];

/// Crates only a command line (the CLI, examples, tests) may depend on.
const CLI_ONLY: &[&str] = &["clap", "indicatif", "ctrlc", "anyhow"];

fn metadata() -> serde_json::Value {
    let out = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

/// `(crate, [(dependency, kind, optional)])` for every workspace package.
fn packages() -> BTreeMap<String, Vec<(String, String, bool)>> {
    let m = metadata();
    let mut out = BTreeMap::new();
    for p in m["packages"].as_array().expect("packages") {
        let deps = p["dependencies"]
            .as_array()
            .expect("dependencies")
            .iter()
            .map(|d| {
                let kind = d["kind"].as_str().unwrap_or("normal").to_owned();
                let optional = d["optional"].as_bool().unwrap_or(false);
                (d["name"].as_str().unwrap_or("").to_owned(), kind, optional)
            })
            .collect();
        out.insert(p["name"].as_str().unwrap_or("").to_owned(), deps);
    }
    out
}

fn layer(name: &str) -> Option<u32> {
    LAYERS.iter().find(|(n, _)| *n == name).map(|&(_, l)| l)
}

#[test]
fn no_dependency_points_back_up() {
    let packages = packages();
    let mut wrong = Vec::new();
    for (name, deps) in &packages {
        let Some(own) = layer(name) else {
            wrong.push(format!("{name} has no layer in tests/tests/crate_graph.rs"));
            continue;
        };
        for (dep, kind, _) in deps {
            if let Some(l) = layer(dep)
                && l >= own
                && !(kind == "dev" && dep == name)
            {
                wrong.push(format!("{name} (layer {own}) -> {dep} (layer {l}, {kind})"));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "dependencies against the flow: {wrong:#?}"
    );
    // The libraries really are separate crates (the restructuring's point).
    for lib in [
        "tp2p-prefs",
        "tp2p-bt",
        "tp2p-task",
        "tp2p-warehouse",
        "tp2p-plan",
        "tp2p-pipeline",
    ] {
        assert!(
            packages.contains_key(lib),
            "{lib} missing from the workspace"
        );
    }
}

#[test]
fn only_command_lines_use_cli_crates() {
    for (name, deps) in packages() {
        if layer(&name).is_some_and(|l| l >= 7) {
            continue;
        }
        for (dep, kind, optional) in deps {
            // An optional clap behind a `clap` feature is how a library offers `ValueEnum`.
            let feature_gated = optional && dep == "clap";
            assert!(
                !CLI_ONLY.contains(&dep.as_str()) || feature_gated,
                "{name} depends on {dep} ({kind}); only the CLI may"
            );
        }
    }
}
