//! `tp2p bridge`'s bad input: refused with exit 2 and a message naming what was wrong, before
//! any socket is opened. (The bridge itself is tested across network namespaces by
//! `host/cli/tests/zenoh_netns.py`, from `.ci/run`.)
#![cfg(feature = "zenoh")]

use assert_cmd::Command;

fn bridge(args: &[&str]) -> (i32, String) {
    let out = Command::cargo_bin("tp2p")
        .unwrap()
        .arg("bridge")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_endpoints_and_tasks_exit_2() {
    let cases: &[(&[&str], &str)] = &[
        (&[], "--zenoh-listen <ENDPOINT>|--zenoh-connect <ENDPOINT>"),
        (
            &["--zenoh-listen", "10.0.0.1:7447"],
            "invalid Zenoh endpoint \"10.0.0.1:7447\"",
        ),
        (
            &["--zenoh-connect", "udp/10.0.0.1:7447"],
            "transport \"udp\" is not built in; use tcp/ADDRESS:PORT",
        ),
        (
            &["--task", "a/b", "--zenoh-listen", "tcp/127.0.0.1:7447"],
            "invalid task name \"a/b\"",
        ),
    ];
    for (args, needle) in cases {
        let (code, err) = bridge(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// The names of the threads of a running `tp2p bridge` once it is up (Zenoh names its workers
/// `app-0`, `acc-0`, `net-0`, `rx-0`, ...), with `ZENOH_RUNTIME` as given (None: unset).
#[cfg(target_os = "linux")]
fn bridge_threads(zenoh_runtime: Option<&str>) -> Vec<String> {
    use std::io::{BufRead, BufReader};
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("config")).unwrap();
    let root = dir.path().join("iox2");
    std::fs::write(
        dir.path().join("config/iceoryx2.toml"),
        format!(
            "[global]\nroot-path = \"{}/\"\nprefix = \"tp2p_thr{}_\"\n",
            root.display(),
            std::process::id()
        ),
    )
    .unwrap();
    // A free loopback port (the listener is dropped before the bridge binds it).
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut cmd = std::process::Command::new(assert_cmd::cargo::cargo_bin("tp2p"));
    cmd.current_dir(dir.path())
        .args(["bridge", "--task", "threads"])
        .args(["--zenoh-listen", &format!("tcp/127.0.0.1:{port}")])
        .env_remove("ZENOH_RUNTIME")
        .stderr(std::process::Stdio::piped());
    if let Some(v) = zenoh_runtime {
        cmd.env("ZENOH_RUNTIME", v);
    }
    let mut child = cmd.spawn().unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let ready = lines.next().unwrap().unwrap();
    assert!(ready.starts_with("tp2p bridge: task threads"), "{ready}");
    let tasks = std::fs::read_dir(format!("/proc/{}/task", child.id())).unwrap();
    let names = tasks
        .map(|t| std::fs::read_to_string(t.unwrap().path().join("comm")).unwrap())
        .map(|n| n.trim().to_owned())
        .collect();
    child.kill().unwrap();
    child.wait().unwrap();
    names
}

/// Zenoh's receive, accept and network runtimes are handed over to its application worker
/// (`tp2p_bridge::ZENOH_RUNTIME`), unless the user's `ZENOH_RUNTIME` says otherwise.
#[cfg(target_os = "linux")]
#[test]
fn the_bridge_runs_zenohs_lean_thread_layout_unless_told_otherwise() {
    let separate = |names: &[String]| {
        names
            .iter()
            .filter(|n| ["acc-", "net-", "rx-"].iter().any(|p| n.starts_with(p)))
            .cloned()
            .collect::<Vec<_>>()
    };
    let lean = bridge_threads(None);
    assert!(lean.iter().any(|n| n == "app-0"), "{lean:?}");
    assert_eq!(separate(&lean), Vec::<String>::new(), "{lean:?}");
    // Zenoh's own default (an empty parameter set): its acceptor and network workers exist.
    let default = bridge_threads(Some("()"));
    assert!(
        ["acc-0", "net-0"]
            .iter()
            .all(|n| separate(&default).iter().any(|d| d == n)),
        "{default:?}"
    );
}
