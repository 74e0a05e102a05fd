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

/// A directory with its own iceoryx2 config (root path and prefix), for processes that must not
/// see other tests' services.
fn workdir(tag: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("config")).unwrap();
    let root = dir.path().join("iox2");
    std::fs::write(
        dir.path().join("config/iceoryx2.toml"),
        format!(
            "[global]\nroot-path = \"{}/\"\nprefix = \"tp2p_{tag}{}_\"\n",
            root.display(),
            std::process::id()
        ),
    )
    .unwrap();
    dir
}

/// A free loopback port (the listener is dropped before anyone binds it).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A child process that is killed when dropped, also when an assertion fails first.
struct Killed(std::process::Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `cmd` (stdout discarded) and returns it with the first line it writes on stderr.
fn first_line(cmd: &mut std::process::Command) -> (Killed, String) {
    use std::io::{BufRead, BufReader};
    let mut child = Killed(
        cmd.stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut lines = BufReader::new(child.0.stderr.take().unwrap()).lines();
    let line = lines.next().unwrap().unwrap();
    (child, line)
}

fn tp2p_in(dir: &std::path::Path, args: &[&str]) -> std::process::Command {
    let mut cmd = std::process::Command::new(assert_cmd::cargo::cargo_bin("tp2p"));
    cmd.current_dir(dir).args(args);
    cmd
}

/// A monitor (or bridge) whose Zenoh side cannot start, because its port is taken, exits 1
/// and leaves no crash behind: the next monitor and bridge of the task start clean.
#[test]
fn a_failed_zenoh_start_leaves_no_crash_behind() {
    let dir = workdir("gaveup");
    let d = dir.path();
    let task = d.join("task.wfa");
    Command::cargo_bin("tp2p")
        .unwrap()
        .args(["compile", "--sequence", "pickup_box,open_door", "-o"])
        .arg(&task)
        .assert()
        .success();
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let busy = format!("tcp/127.0.0.1:{}", taken.local_addr().unwrap().port());
    let monitor = ["monitor", "--wfa", "task.wfa", "--task", "gaveup"];
    let run = |args: &[&str]| {
        Command::cargo_bin("tp2p")
            .unwrap()
            .current_dir(d)
            .args(args)
            .output()
            .unwrap()
    };
    for args in [
        [&monitor[..], &["--zenoh-listen", &busy]].concat(),
        vec!["bridge", "--task", "gaveup", "--zenoh-listen", &busy],
    ] {
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("cannot open the Zenoh session"),
            "{args:?}: {err}"
        );
    }
    let free = format!("tcp/127.0.0.1:{}", free_port());
    for args in [
        &monitor[..],
        &["bridge", "--task", "gaveup", "--zenoh-listen", &free],
    ] {
        let (_child, line) = first_line(&mut tp2p_in(d, args));
        assert!(
            line.contains("task gaveup") && !line.contains("died"),
            "{args:?}: {line}"
        );
    }
}

/// The names of the threads of a running `tp2p bridge` once it is up (Zenoh names its workers
/// `app-0`, `acc-0`, `net-0`, `rx-0`, ...), with `ZENOH_RUNTIME` as given (None: unset).
#[cfg(target_os = "linux")]
fn bridge_threads(zenoh_runtime: Option<&str>) -> Vec<String> {
    let dir = workdir("thr");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let args = ["bridge", "--task", "threads", "--zenoh-listen", &endpoint];
    let mut cmd = tp2p_in(dir.path(), &args);
    cmd.env_remove("ZENOH_RUNTIME");
    if let Some(v) = zenoh_runtime {
        cmd.env("ZENOH_RUNTIME", v);
    }
    let (child, ready) = first_line(&mut cmd);
    assert!(ready.starts_with("tp2p bridge: task threads"), "{ready}");
    let tasks = std::fs::read_dir(format!("/proc/{}/task", child.0.id())).unwrap();
    tasks
        .map(|t| std::fs::read_to_string(t.unwrap().path().join("comm")).unwrap())
        .map(|n| n.trim().to_owned())
        .collect()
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
