//! The C API (`monitor-c/`, crate tp2p-monitor-c) from C and C++, driven from here: builds its
//! static library (its own workspace, panic = "abort"), writes the cases the C suite replays
//! (random words stepped by the Rust monitor with both shapers; every truncation and many
//! corruptions of task files, loaded by the Rust loader), compiles `monitor-c/tests/c/*.c` with
//! gcc (`-std=c99 -Wall -Wextra -Werror`, address and undefined-behaviour sanitizers) and the
//! C++17 RAII test with g++, runs them, and compiles the headers alone with `-pedantic` as C99,
//! C11 and C++17.
//!
//! Needs gcc and g++; without them the tests are skipped, unless `TP2P_REQUIRE_C=1` (as `.ci/run`
//! sets), which makes a missing compiler a failure.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tp2p_monitor::{EpisodeEnd, Event, Params, RewardShaper, StepKind, TaskFile};

const CAPACITY: usize = 64;
type Task<'a> = TaskFile<'a, CAPACITY, CAPACITY>;

/// `monitor-c/`.
fn crate_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../monitor-c")
}

/// `libtp2p_monitor_c.a`, built once per run in `monitor-c/target` (as a C user builds it).
fn static_lib() -> &'static Path {
    static LIB: OnceLock<PathBuf> = OnceLock::new();
    LIB.get_or_init(|| {
        let dir = crate_dir();
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        run(Command::new(cargo)
            // `rustc --crate-type staticlib`: cargo applies the profile's LTO only when the
            // static library is the one crate type it builds.
            .args([
                "rustc",
                "--release",
                "--locked",
                "--quiet",
                "--crate-type",
                "staticlib",
            ])
            .current_dir(&dir)
            .env("CARGO_TARGET_DIR", dir.join("target"))
            .env_remove("RUSTFLAGS")
            .env_remove("CARGO_ENCODED_RUSTFLAGS"));
        dir.join("target/release/libtp2p_monitor_c.a")
    })
}

/// The task `scripts/embedded-check` compiles with `tp2p compile` (7 events, p = 1.5, c = 0.5;
/// as `tests/shared/target_checks.rs`'s `HOST_*`).
fn host_task_bytes() -> Vec<u8> {
    let names = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
    let sequence = names(&[
        "pickup_key",
        "open_door",
        "close_door",
        "drop_key",
        "pickup_box",
    ]);
    let extra = names(&["pickup_ball", "drop_box"]);
    let params = Params::new(1.5, 0.5).expect("params");
    let compiled = tp2p_task::compile(&sequence, &extra, params).expect("compile");
    compiled.to_bytes().expect("encode")
}

fn hex(bytes: &[u8]) -> String {
    if bytes.is_empty() {
        return "-".into();
    }
    bytes.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

/// `L HEX Ok N K` or `L HEX Err ERROR`: what the Rust loader says about these bytes.
fn load_line(out: &mut String, bytes: &[u8]) {
    match Task::load(bytes) {
        Ok(t) => {
            let _ = writeln!(
                out,
                "L {} Ok {} {}",
                hex(bytes),
                t.wfa().len(),
                t.wfa().n_events()
            );
        }
        Err(e) => {
            let name = format!("{e:?}").replace(' ', "");
            let _ = writeln!(out, "L {} Err {name}", hex(bytes));
        }
    }
}

/// Every strict prefix, and random edits: byte changes, insertions, deletions, header fields.
fn load_cases(out: &mut String, file: &[u8], rng: &mut ChaCha8Rng) {
    for len in 0..file.len() {
        load_line(out, &file[..len]);
    }
    for _ in 0..600 {
        let mut b = file.to_vec();
        for _ in 0..rng.random_range(1..=3) {
            let at = rng.random_range(0..b.len());
            match rng.random_range(0..4) {
                0 => b[at] = rng.random(),
                1 => b[at] ^= 1 << rng.random_range(0..8),
                2 => b.insert(at, rng.random()),
                _ => {
                    b.remove(at);
                }
            }
            if b.is_empty() {
                break;
            }
        }
        load_line(out, &b);
    }
}

fn bits(x: f64) -> String {
    format!("{:x}", x.to_bits())
}

/// A random word for `task`, stepped by the Rust monitor with both shapers: `W`, one `S` per
/// event, `E` with the final state.
fn word_case(out: &mut String, which: &str, task: &Task<'_>, rng: &mut ChaCha8Rng) {
    let paper = RewardShaper::paper(1.0, 0.1).expect("paper");
    let potential = RewardShaper::potential(0.99, 3.0).expect("potential");
    let mut m = task.monitor();
    let k = task.wfa().n_events();
    let len = rng.random_range(0..40);
    let _ = writeln!(out, "W {which}");
    for i in 0..len {
        let e = match rng.random_range(0..100) {
            0..40 => Event::EPSILON,
            40..55 => m.expected().unwrap_or(Event::EPSILON),
            55..60 => Event::new(rng.random_range(k..k + 3)),
            60..62 => Event::new(rng.random_range(u16::MAX - 2..u16::MAX)),
            62..67 => Event::OTHER,
            _ => Event::new(rng.random_range(0..k)),
        };
        // The last step ends the episode, either way; now and then one ends early.
        let end = match (i + 1 == len, rng.random_range(0..20)) {
            (true, 0..10) | (false, 0) => EpisodeEnd::Terminated,
            (true, _) | (false, 1) => EpisodeEnd::Truncated,
            _ => EpisodeEnd::Running,
        };
        match m.step(e) {
            Ok(s) => {
                let kind = match s.kind {
                    StepKind::Advanced => "Advanced",
                    StepKind::Deviated => "Deviated",
                    StepKind::Epsilon => "Epsilon",
                };
                let r_paper = paper.reward(0.0, &s, m.len(), end).shaping;
                let r_pot = potential.reward(0.0, &s, m.len(), end).shaping;
                let _ = writeln!(
                    out,
                    "S {} {end:?} {kind} {} {} {} {}",
                    e.id(),
                    s.from,
                    s.to,
                    bits(r_paper),
                    bits(r_pot)
                );
            }
            Err(err) => {
                let _ = writeln!(out, "S {} {end:?} {err:?} - - - -", e.id());
            }
        }
    }
    let st = m.state();
    let _ = writeln!(
        out,
        "E {} {} {} {} {} {}",
        st.progress,
        st.deviations,
        bits(m.score()),
        bits(m.log_score()),
        u8::from(m.is_done()),
        m.expected().unwrap_or(Event::EPSILON).id()
    );
}

fn cases(golden: &[u8], host: &[u8]) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let mut out = String::new();
    load_cases(&mut out, golden, &mut rng);
    load_cases(&mut out, host, &mut rng);
    let g = Task::load(golden).expect("golden loads");
    let h = Task::load(host).expect("host loads");
    for _ in 0..300 {
        word_case(&mut out, "golden", &g, &mut rng);
        word_case(&mut out, "host", &h, &mut rng);
    }
    out
}

/// Whether `cc --version` runs; a missing compiler skips the test unless `TP2P_REQUIRE_C` is set.
fn have(cc: &str) -> bool {
    let ok = Command::new(cc)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("TP2P_REQUIRE_C").is_none(),
            "{cc} is missing and TP2P_REQUIRE_C is set"
        );
        eprintln!("skipped: {cc} is not installed");
    }
    ok
}

fn run(cmd: &mut Command) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{cmd:?} failed:\n{text}");
    text
}

const C_FLAGS: [&str; 8] = [
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-g",
    "-O1",
    "-fsanitize=address,undefined",
    "-fno-sanitize-recover=all",
];

fn work_dir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temporary directory")
}

#[test]
fn c_suite_under_sanitizers_agrees_with_the_rust_monitor() {
    if !have("gcc") {
        return;
    }
    let dir = work_dir();
    let golden = std::fs::read(crate_dir().join("../docs/example2.wfa")).expect("golden file");
    let host = host_task_bytes();
    let (golden_path, host_path) = (dir.path().join("golden.wfa"), dir.path().join("host.wfa"));
    std::fs::write(&golden_path, &golden).expect("write");
    std::fs::write(&host_path, &host).expect("write");
    let cases_path = dir.path().join("cases.txt");
    std::fs::write(&cases_path, cases(&golden, &host)).expect("write cases");
    let exe = dir.path().join("test_host");
    let c = crate_dir().join("tests/c");
    run(Command::new("gcc")
        .args(C_FLAGS)
        .arg("-I")
        .arg(crate_dir().join("include"))
        .arg(c.join("test_host.c"))
        .arg(c.join("checks.c"))
        .arg(static_lib())
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe));
    let out = run(Command::new(&exe)
        .arg(&golden_path)
        .arg(&host_path)
        .arg(&cases_path)
        .env("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0"));
    println!("{out}");
    assert!(out.contains("c-suite: 18 passed, 0 failed"), "{out}");
}

#[test]
fn cpp_raii_wrapper_under_sanitizers() {
    if !have("g++") {
        return;
    }
    let dir = work_dir();
    let exe = dir.path().join("test_cpp");
    run(Command::new("g++")
        .args(["-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic"])
        .args(["-fno-exceptions", "-fno-rtti", "-g", "-O1"])
        .args(["-fsanitize=address,undefined", "-fno-sanitize-recover=all"])
        .arg("-I")
        .arg(crate_dir().join("include"))
        .arg(crate_dir().join("tests/c/test_cpp.cpp"))
        .arg(static_lib())
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe));
    let out = run(Command::new(&exe).arg(crate_dir().join("../docs/example2.wfa")));
    println!("{out}");
    assert!(out.contains("c++: "), "{out}");
}

#[test]
fn headers_alone_compile_pedantic_as_c99_and_cpp17() {
    if !have("gcc") || !have("g++") {
        return;
    }
    let include = crate_dir().join("include");
    let strict = ["-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only"];
    for std in ["-std=c99", "-std=c11", "-std=gnu99"] {
        run(Command::new("gcc")
            .arg(std)
            .args(strict)
            .args(["-x", "c"])
            .arg(include.join("tp2p_monitor.h")));
    }
    for header in ["tp2p_monitor.h", "tp2p_monitor.hpp"] {
        run(Command::new("g++")
            .args(["-std=c++17", "-fno-exceptions"])
            .args(strict)
            .args(["-x", "c++"])
            .arg(include.join(header)));
    }
}
