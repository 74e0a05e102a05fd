//! `tp2p train` and `tp2p study` end to end (tiny budgets: fields, files and exit codes, not
//! learning quality, which the study measures), and the pipeline's room vocabulary.

use assert_cmd::Command;
use tempfile::TempDir;
use tp2p_pipeline::{self as pipeline, PipelineConfig};
use tp2p_plan::warehouse::WarehouseSystem;

fn tp2p(dir: &std::path::Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tp2p"));
    c.current_dir(dir);
    c
}

#[test]
fn zero_frames_is_bad_usage_for_train_and_study() {
    let dir = TempDir::new().unwrap();
    for args in [
        &["train", "--frames", "0"][..],
        &["study", "--frames", "0", "--out", "s"][..],
    ] {
        let out = tp2p(dir.path()).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("'--frames <N>'") && err.contains("at least 1 frame"),
            "{err}"
        );
        assert!(out.stdout.is_empty());
    }
    // Nothing was written.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn train_json_has_the_documented_fields() {
    let dir = TempDir::new().unwrap();
    let out = tp2p(dir.path())
        .args([
            "train",
            "--arm",
            "wfa-paper",
            "--frames",
            "1024",
            "--eval-layouts",
            "2",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "arm",
        "frames",
        "seed",
        "success_rate",
        "env_return",
        "shaped_return",
        "frames_to_90",
        "wall_s",
        "frames_per_s",
    ] {
        assert!(v.get(k).is_some(), "missing {k}: {v}");
    }
    assert_eq!(v["arm"], "wfa-paper");
    assert_eq!(v["frames"], 1024);
    assert_eq!(v["eval"]["episodes"], 2);
    // sigma_max came from the simulated pipeline, in the room vocabulary.
    let sigma: Vec<&str> = v["sigma_max"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|s| s.as_str())
        .collect();
    assert!(sigma.contains(&"enter_room2"), "{sigma:?}");
}

#[test]
fn study_writes_its_three_files() {
    let dir = TempDir::new().unwrap();
    let out = tp2p(dir.path())
        .args([
            "study",
            "--arms",
            "plain,wfa-state",
            "--seeds",
            "1",
            "--frames",
            "1024",
            "--eval-layouts",
            "1",
            "--out",
            "s",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["study.csv", "study.json", "study.svg"] {
        let len = std::fs::metadata(dir.path().join("s").join(f))
            .unwrap()
            .len();
        assert!(len > 0, "{f}");
    }
    let csv = std::fs::read_to_string(dir.path().join("s/study.csv")).unwrap();
    assert!(csv.starts_with("arm,learner,seed,frames,"), "{csv}");
    assert_eq!(
        csv.lines()
            .filter(|l| l.starts_with("wfa-state,ppo,0,"))
            .count(),
        1
    );
}

#[test]
fn bad_learner_input_exits_2_naming_it() {
    let dir = TempDir::new().unwrap();
    let out = tp2p(dir.path())
        .args(["train", "--wfa", "missing.wfa", "--frames", "512"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.wfa"));
    let out = tp2p(dir.path())
        .args([
            "train", "--arm", "plain", "--slip", "1.5", "--frames", "512",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("1.5"));
    let out = tp2p(dir.path())
        .args(["train", "--r-p", "-1", "--frames", "512"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn with_room_events_the_simulated_judgments_rank_the_passing_word_first() {
    let want = [
        "pickup_key",
        "open_door",
        "enter_room2",
        "close_door",
        "drop_key",
        "pickup_box",
    ];
    let mut hits = 0;
    for seed in 0..10 {
        let mut config = PipelineConfig {
            seed,
            ..PipelineConfig::default()
        };
        config.rollouts.observed = WarehouseSystem::OBSERVED_WITH_ROOMS.to_vec();
        let r = pipeline::run(&config, |_| {}).unwrap();
        hits += usize::from(r.sigma_max == want);
    }
    eprintln!("the room word came first in {hits}/10 pipeline runs");
    assert!(hits >= 7, "the room word came first in {hits}/10 runs");
}

#[test]
fn the_learners_warehouse_labels_and_succeeds_as_the_pipeline_records() {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use tp2p_learn::{Env, WarehouseEnv};
    use tp2p_pipeline::rollouts::{self, RolloutConfig};
    use tp2p_warehouse::{Action, Warehouse};

    // Rollouts that aim at the true order without noise, recorded in the room vocabulary.
    let config = RolloutConfig {
        count: 3,
        p_true_order: 1.0,
        noise_levels: vec![0.0],
        observed: WarehouseSystem::OBSERVED_WITH_ROOMS.to_vec(),
        ..RolloutConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut checked = 0;
    for layout in [5_u64, 17, 42] {
        let env = Warehouse::from_seed(layout);
        for r in rollouts::generate(&env, &config, &mut rng) {
            let mut learner_env = WarehouseEnv::new(0.0).unwrap();
            learner_env.reset(layout);
            let names = learner_env.events();
            let (mut word, mut success) = (Vec::new(), false);
            for a in &r.actions {
                let i = Action::PAPER.iter().position(|b| b == a).unwrap();
                let o = learner_env.step(i, &mut rng);
                word.extend(o.event.map(|e| names[e].clone()));
                success |= o.success;
            }
            assert_eq!(word, r.word, "layout {layout}");
            assert_eq!(success, r.hidden.task_done, "layout {layout}");
            checked += usize::from(success);
        }
    }
    assert!(checked >= 6, "only {checked} of 9 rollouts did the task");
}
