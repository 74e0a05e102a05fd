//! `tp2p monitor` / `emit` / `watch` against real processes over iceoryx2: the contract of
//! `docs/ipc.md` and the reliability cases of issue #4. Each test has its own iceoryx2
//! root-path and prefix (a `config/iceoryx2.toml` in its own working directory) and its own
//! task name, so tests running in parallel cannot see each other. Every wait is bounded; no
//! test asserts how long anything took.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use tp2p_ipc::{Event, Node, Progress, Publisher, Subscriber, Task, Wait, flags};

const LONG: Duration = Duration::from_secs(10);
const SHORT: Duration = Duration::from_millis(300);

fn tp2p() -> &'static str {
    env!("CARGO_BIN_EXE_tp2p")
}

/// A working directory with its own iceoryx2 config and the paper's Example 2 task file.
struct Env {
    dir: tempfile::TempDir,
    task: Task,
    node: Node,
}

impl Env {
    fn new(name: &str) -> Self {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("config")).unwrap();
        let cfg = dir.path().join("config/iceoryx2.toml");
        std::fs::write(
            &cfg,
            format!(
                "[global]\nroot-path = \"{}/iox2/\"\nprefix = \"tp2p_test_{name}_\"\n",
                dir.path().display()
            ),
        )
        .unwrap();
        let status = Command::new(tp2p())
            .args(["compile", "--sequence", "pickup_box,open_door"])
            .args(["--events", "pickup_ball", "-o", "task.wfa"])
            .current_dir(dir.path())
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(status.success());
        let config = tp2p_ipc::config_from_file(&cfg).unwrap();
        let node = Node::with_config("test", &config).unwrap();
        Self {
            task: Task::new(name).unwrap(),
            dir,
            node,
        }
    }

    fn path(&self, f: &str) -> PathBuf {
        self.dir.path().join(f)
    }

    fn cmd(&self, args: &[&str]) -> Command {
        let mut c = Command::new(tp2p());
        c.args(args).current_dir(self.dir.path());
        c
    }

    /// `tp2p monitor` for `task`, stderr to `<log>`.
    fn daemon(&self, task: &str, log: &str) -> Proc {
        self.daemon_with(task, log, &[])
    }

    fn daemon_with(&self, task: &str, log: &str, extra: &[&str]) -> Proc {
        let err = std::fs::File::create(self.path(log)).unwrap();
        let mut args = vec!["monitor", "--wfa", "task.wfa", "--task", task];
        args.extend_from_slice(extra);
        let child = self
            .cmd(&args)
            .stdout(Stdio::null())
            .stderr(err)
            .spawn()
            .unwrap();
        Proc(child)
    }

    fn publisher(&self) -> Publisher<Event> {
        self.node.event_publisher(&self.task).unwrap()
    }

    fn subscriber(&self) -> Subscriber<Progress> {
        self.node
            .progress_subscriber(&self.task, Wait::Blocking)
            .unwrap()
    }

    fn log(&self, log: &str) -> String {
        std::fs::read_to_string(self.path(log)).unwrap()
    }
}

/// A child process killed on drop.
struct Proc(Child);

impl Proc {
    fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([sig, &self.0.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok);
    }

    /// Waits (bounded) for the exit code.
    fn wait(&mut self) -> Option<i32> {
        let end = Instant::now() + LONG;
        while Instant::now() < end {
            if let Some(s) = self.0.try_wait().unwrap() {
                return s.code();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("process {} did not exit", self.0.id());
    }

    fn alive(&mut self) -> bool {
        self.0.try_wait().unwrap().is_none()
    }
}

impl Drop for Proc {
    /// SIGTERM first, so a daemon removes its shared memory; SIGKILL if it does not go.
    fn drop(&mut self) {
        if self.alive() {
            let _ = Command::new("kill")
                .args(["-TERM", &self.0.id().to_string()])
                .status();
            let end = Instant::now() + Duration::from_secs(5);
            while self.alive() && Instant::now() < end {
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Drop for Env {
    /// Removes what processes killed by a test left in /dev/shm (the root-path, where iceoryx2
    /// would find them later, is deleted with the temporary directory).
    fn drop(&mut self) {
        self.node.cleanup_dead_nodes();
    }
}

/// Waits until the events service has `n` subscribers (the daemon is up).
fn wait_subscribers(p: &Publisher<Event>, n: usize) {
    let end = Instant::now() + LONG;
    while p.subscribers() < n {
        assert!(
            Instant::now() < end,
            "no monitor subscribed to {}",
            p.service()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn wait_log(env: &Env, log: &str, needle: &str) {
    let end = Instant::now() + LONG;
    while !env.path(log).exists() || !env.log(log).contains(needle) {
        assert!(Instant::now() < end, "{log} never said {needle:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn recv(s: &Subscriber<Progress>) -> Progress {
    s.recv_timeout(LONG)
        .unwrap()
        .unwrap_or_else(|| panic!("no progress on {}", s.service()))
        .value
}

fn ln(x: f64) -> f64 {
    x.ln()
}

#[test]
fn paper_example2_through_the_daemon() {
    let env = Env::new("ex2");
    let _d = env.daemon("ex2", "d.log");
    let sub = env.subscriber();
    let mut publ = env.publisher();
    wait_subscribers(&publ, 1);
    // pickup_box pickup_box open_door: f = 1.25, 1.25·0.75, 1.25·0.75·1.25 (Example 2).
    let want = [
        (0u16, 1u16, ln(1.25), 1.0, 0u16),
        (0, 1, ln(1.25) + ln(0.75), -1.0, flags::DEVIATED),
        (1, 2, 2.0 * ln(1.25) + ln(0.75), 1.0, flags::DONE),
    ];
    for (i, &(id, k, log_f, reward, fl)) in want.iter().enumerate() {
        let e = publ.emit_stamped(id, 1000 + i as u64).unwrap();
        let p = recv(&sub);
        assert_eq!(
            (p.seq, p.event_seq, p.stamp_ns),
            (i as u64, e.seq, 1000 + i as u64)
        );
        assert_eq!((p.event, p.progress, p.length, p.flags), (id, k, 2, fl));
        assert!((p.log_score - log_f).abs() < 1e-12, "{p:?}");
        assert!((p.reward - reward).abs() < 1e-12, "{p:?}");
    }
    assert!((recv_none(&sub)).is_none());
}

fn recv_none(s: &Subscriber<Progress>) -> Option<Progress> {
    s.recv_timeout(SHORT).unwrap().map(|r| r.value)
}

#[test]
fn emit_rejects_unknown_names_before_sending_anything() {
    let env = Env::new("emit_unknown");
    let _d = env.daemon("emit_unknown", "d.log");
    let sub = env.subscriber();
    wait_subscribers(&env.publisher(), 1);
    let out = env
        .cmd(&["emit", "--wfa", "task.wfa", "--task", "emit_unknown"])
        .args(["pickup_box", "fly"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("\"fly\"") && err.contains("pickup_box, open_door, pickup_ball"),
        "{err}"
    );
    assert!(
        recv_none(&sub).is_none(),
        "emit sent before checking every name"
    );
    // The same command with known names reaches the daemon, even though emit exits at once.
    let out = env
        .cmd(&["emit", "--wfa", "task.wfa", "--task", "emit_unknown"])
        .args(["pickup_box", "open_door"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(recv(&sub).progress, 1);
    let p = recv(&sub);
    assert_eq!((p.progress, p.flags), (2, flags::DONE));
}

#[test]
fn killed_daemon_restarts_flagged_and_subscribers_continue() {
    let env = Env::new("restart");
    let mut d = env.daemon("restart", "d1.log");
    let sub = env.subscriber();
    let mut publ = env.publisher();
    wait_subscribers(&publ, 1);
    publ.emit(0).unwrap();
    let p = recv(&sub);
    assert_eq!((p.progress, p.flags & flags::RESTARTED), (1, 0));
    d.signal("-KILL");
    d.wait();
    publ.emit(1).unwrap(); // lost: nobody listens
    let _d2 = env.daemon("restart", "d2.log");
    // The dead daemon's port may still be counted until the new node cleans it up; the new
    // daemon prints its first line once its own ports exist.
    wait_log(&env, "d2.log", "tp2p monitor: task");
    let e = publ.emit(0).unwrap();
    let p = recv(&sub);
    // A fresh monitor (progress seq 0, k = 1 again) that says it restarted and that it never
    // saw seq 0 and 1 (the first went to the dead daemon, the second to nobody).
    assert_eq!((p.seq, p.event_seq, p.progress), (0, e.seq, 1), "{p:?}");
    assert_eq!(p.flags, flags::RESTARTED | flags::GAP, "{p:?}");
    let log = env.log("d2.log");
    assert!(log.contains("previous monitor of this task died"), "{log}");
    assert!(log.contains("2 event(s) lost before seq 2"), "{log}");
}

#[test]
fn clean_stop_is_not_a_restart_and_a_second_daemon_is_refused() {
    let env = Env::new("clean");
    let mut d = env.daemon("clean", "d1.log");
    let publ = env.publisher();
    wait_subscribers(&publ, 1);
    let out = env
        .cmd(&["monitor", "--wfa", "task.wfa", "--task", "clean"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("another tp2p monitor"));
    d.signal("-INT");
    assert_eq!(d.wait(), Some(0), "{}", env.log("d1.log"));
    let mut publ = publ;
    let sub = env.subscriber();
    let mut d2 = env.daemon("clean", "d2.log");
    wait_subscribers(&publ, 1);
    publ.emit(0).unwrap();
    assert_eq!(recv(&sub).flags & flags::RESTARTED, 0);
    d2.signal("-TERM");
    assert_eq!(d2.wait(), Some(0));
}

#[test]
fn killed_subscriber_does_not_stop_the_daemon() {
    let env = Env::new("killsub");
    let mut d = env.daemon("killsub", "d.log");
    let sub = env.subscriber();
    let mut publ = env.publisher();
    wait_subscribers(&publ, 1);
    let mut watch = env
        .cmd(&["watch", "--task", "killsub", "--wfa", "task.wfa", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stdout = watch.stdout.take().unwrap();
    let watch = Proc(watch);
    // Wait until watch is connected: it sees a progress.
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for l in BufReader::new(stdout).lines() {
            if tx.send(l.unwrap()).is_err() {
                break;
            }
        }
    });
    let end = Instant::now() + LONG;
    let first = loop {
        publ.emit(2).unwrap();
        recv(&sub);
        if let Ok(l) = rx.recv_timeout(Duration::from_millis(100)) {
            break l;
        }
        assert!(Instant::now() < end, "watch printed nothing");
    };
    assert!(first.contains("\"event_name\":\"pickup_ball\""), "{first}");
    watch.signal("-KILL");
    drop(watch);
    for id in [0, 1] {
        publ.emit(id).unwrap();
    }
    while let Some(p) = recv_none(&sub) {
        if p.event == 1 {
            assert!(p.is_done());
            assert!(d.alive());
            return;
        }
    }
    panic!("the daemon stopped publishing after its subscriber was killed");
}

#[test]
fn slow_subscriber_never_blocks_the_daemon_and_sees_seq_gaps() {
    let env = Env::new("slow");
    let mut d = env.daemon("slow", "d.log");
    assert!(d.alive());
    let slow = env.subscriber(); // never reads until the end
    let fast = env.subscriber();
    let mut publ = env.publisher();
    wait_subscribers(&publ, 1);
    let total = 2000u64;
    let mut got = Vec::new();
    for batch in 0..total / 100 {
        for i in 0..100 {
            publ.emit(u16::from((batch + i) % 2 == 1)).unwrap();
        }
        while (got.len() as u64) < (batch + 1) * 100 {
            got.push(recv(&fast).seq);
        }
    }
    assert_eq!(
        got,
        (0..total).collect::<Vec<_>>(),
        "the fast subscriber lost progress"
    );
    let mut seen = Vec::new();
    while let Some(r) = slow.try_recv().unwrap() {
        seen.push(r.value.seq);
    }
    assert!(
        !seen.is_empty() && (seen.len() as u64) < total,
        "{}",
        seen.len()
    );
    assert!(seen.windows(2).all(|w| w[0] < w[1]));
    assert!(
        seen[0] > 0,
        "the slow subscriber's oldest samples should have been dropped"
    );
    assert_eq!(*seen.last().unwrap(), total - 1);
    assert!(d.alive());
}

#[test]
fn unknown_ids_are_counted_and_reported_not_fatal() {
    let env = Env::new("unknown");
    let mut d = env.daemon_with("unknown", "d.log", &["--unknown", "ignore"]);
    let sub = env.subscriber();
    let mut publ = env.publisher();
    wait_subscribers(&publ, 1);
    for id in [0, 3, 9, u16::MAX, 1] {
        publ.emit(id).unwrap();
    }
    let a = recv(&sub);
    let b = recv(&sub);
    assert_eq!((a.event, a.progress, b.event, b.progress), (0, 1, 1, 2));
    assert_eq!(b.event_seq, 4);
    assert!(recv_none(&sub).is_none());
    assert!(d.alive());
    d.signal("-TERM");
    assert_eq!(d.wait(), Some(0));
    let log = env.log("d.log");
    assert!(
        log.contains("event id 9 (seq 2) is not in the vocabulary"),
        "{log}"
    );
    assert!(
        log.contains("5 events, 2 progress published, 0 lost in 0 gaps, 3 unknown ids"),
        "{log}"
    );
}

#[test]
fn two_tasks_side_by_side_are_isolated() {
    let env = Env::new("task_a");
    let other = Task::new("task_b").unwrap();
    let _a = env.daemon("task_a", "a.log");
    let _b = env.daemon("task_b", "b.log");
    let sub_a = env.subscriber();
    let sub_b = env
        .node
        .progress_subscriber(&other, Wait::Blocking)
        .unwrap();
    let mut pub_a = env.publisher();
    let mut pub_b = env.node.event_publisher(&other).unwrap();
    wait_subscribers(&pub_a, 1);
    wait_subscribers(&pub_b, 1);
    pub_b.emit(0).unwrap();
    pub_b.emit(1).unwrap();
    assert_eq!(recv(&sub_b).progress, 1);
    assert!(recv(&sub_b).is_done());
    assert!(recv_none(&sub_a).is_none(), "task_a saw task_b's progress");
    pub_a.emit(2).unwrap();
    let p = recv(&sub_a);
    assert_eq!((p.seq, p.event, p.progress), (0, 2, 0));
    assert!(recv_none(&sub_b).is_none());
}

#[test]
fn late_joiner_gets_the_latest_progress() {
    let env = Env::new("late");
    let _d = env.daemon("late", "d.log");
    let mut publ = env.publisher();
    wait_subscribers(&publ, 1);
    let early = env.subscriber();
    publ.emit(0).unwrap();
    publ.emit(2).unwrap();
    recv(&early);
    recv(&early);
    // Joins after both: the history (size 1) hands it the latest one, seq 1.
    let late = env.subscriber();
    let p = late.latest(LONG).unwrap().unwrap().value;
    assert_eq!(
        (p.seq, p.event, p.progress, p.flags),
        (1, 2, 1, flags::DEVIATED)
    );
}

#[test]
fn watch_prints_bar_stage_score_and_reward() {
    let env = Env::new("watchtxt");
    let _d = env.daemon("watchtxt", "d.log");
    let mut publ = env.publisher();
    wait_subscribers(&publ, 1);
    let watch = env
        .cmd(&[
            "watch", "--task", "watchtxt", "--wfa", "task.wfa", "--count", "2",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Feed events until the watcher, once connected, has printed two lines.
    let mut w = Proc(watch);
    let end = Instant::now() + LONG;
    let mut sent = 0;
    while w.alive() {
        assert!(Instant::now() < end, "watch did not finish");
        if sent < 200 {
            publ.emit(if sent == 0 { 0 } else { 2 }).unwrap();
            sent += 1;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut out = String::new();
    std::io::Read::read_to_string(w.0.stdout.as_mut().unwrap(), &mut out).unwrap();
    let first = out.lines().next().unwrap();
    assert!(first.starts_with('['), "{out}");
    assert!(first.contains("/2  "), "{out}");
    assert!(
        first.contains("score ") && first.contains("reward "),
        "{out}"
    );
    assert!(
        first.contains("-> next open_door") || first.contains("-> next pickup_box"),
        "{out}"
    );
}

#[test]
fn unknown_ids_are_off_task_by_default() {
    let env = Env::new("offtask");
    let mut d = env.daemon("offtask", "d.log");
    let sub = env.subscriber();
    let mut publ = env.publisher();
    wait_subscribers(&publ, 1);
    for id in [0, 9, u16::MAX, 1] {
        publ.emit(id).unwrap();
    }
    // id 9 is outside the vocabulary: a deviation (progress stays 1, DEVIATED); ε is not a step.
    let got: Vec<(u16, u16, bool)> = (0..3)
        .map(|_| {
            let p = recv(&sub);
            (p.event, p.progress, p.deviated())
        })
        .collect();
    assert_eq!(got, [(0, 1, false), (9, 1, true), (1, 2, false)]);
    assert!(recv_none(&sub).is_none());
    d.signal("-TERM");
    assert_eq!(d.wait(), Some(0));
    let log = env.log("d.log");
    assert!(
        log.contains("4 events, 3 progress published, 0 lost in 0 gaps, 2 unknown ids"),
        "{log}"
    );
}
