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
