//! Event → progress latency through the monitor daemon, one run, four transports:
//! iceoryx2 with adaptive waits (the default: spin briefly, then sleep), iceoryx2 with blocking
//! waits, iceoryx2 with busy polling on both sides, and a Unix-socket baseline (a server process that reads the same 24-byte `tp2p.Event`, steps the
//! same monitor and writes the same 48-byte `tp2p.Progress`). Not a test: it prints a table.
//!
//! ```sh
//! cargo build --release -p tp2p-cli
//! cargo run --release -p tp2p-examples --example ipc_latency -- target/release/tp2p [ROUNDS]
//! ```

use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use tp2p_ipc::{Event, Node, Progress, Task, Wait};
use tp2p_monitor::{AcceptingWfa, Params};

const WARMUP: usize = 500;

/// Stops a child on drop: SIGTERM first, so the daemon removes its shared memory.
struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.0.id().to_string()])
            .status();
        let end = Instant::now() + Duration::from_secs(5);
        while matches!(self.0.try_wait(), Ok(None)) && Instant::now() < end {
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The Unix-socket server: the daemon's work (step, build progress) on the same payloads.
fn uds_server(path: &Path) -> Result<(), Box<dyn core::error::Error>> {
    let wfa = AcceptingWfa::<8>::new(
        &[tp2p_monitor::Event::new(0), tp2p_monitor::Event::new(1)],
        3,
        Params::paper(),
    )?;
    let mut m = wfa.monitor();
    let listener = UnixListener::bind(path)?;
    let (mut s, _) = listener.accept()?;
    let mut buf = [0u8; Event::SIZE];
    let mut seq = 0;
    while s.read_exact(&mut buf).is_ok() {
        let e = Event::from_bytes(&buf).ok_or("short event")?;
        let id = e.event;
        m.step(tp2p_monitor::Event::new(id))?;
        let p = Progress {
            seq,
            event_seq: e.seq,
            stamp_ns: e.stamp_ns,
            log_score: m.log_score(),
            reward: 0.0,
            event: id,
            progress: m.progress(),
            length: m.len(),
            flags: 0,
        };
        seq += 1;
        s.write_all(&p.to_bytes())?;
    }
    Ok(())
}

fn percentiles(mut v: Vec<Duration>) -> (f64, f64, f64) {
    v.sort();
    let us = |d: Duration| d.as_secs_f64() * 1e6;
    // Nearest-rank percentiles: index ⌈q·len/100⌉ − 1, in integers.
    let at = |q: usize| us(v[(q * v.len()).div_ceil(100).saturating_sub(1)]);
    let mean = us(v.iter().sum::<Duration>()) / v.len() as f64;
    (at(50), at(99), mean)
}

fn iceoryx(
    tp2p: &Path,
    dir: &Path,
    node: &Node,
    wait: Wait,
    rounds: usize,
) -> Result<Vec<Duration>, Box<dyn core::error::Error>> {
    let mode = match wait {
        Wait::Adaptive => "adaptive",
        Wait::Blocking => "blocking",
        Wait::BusyPoll => "busy-poll",
    };
    let name = format!("bench_{mode}");
    let task = Task::new(&name)?;
    let args = [
        "monitor",
        "--wfa",
        "bench.wfa",
        "--task",
        &name,
        "--wait",
        mode,
    ];
    let _d = Kill(
        Command::new(tp2p)
            .args(args)
            .current_dir(dir)
            .stderr(Stdio::null())
            .spawn()?,
    );
    let mut events = node.event_publisher(&task)?;
    let progress = node.progress_subscriber(&task, wait)?;
    let end = Instant::now() + Duration::from_secs(10);
    while events.subscribers() == 0 {
        if Instant::now() > end {
            return Err("the daemon did not start".into());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut out = Vec::with_capacity(rounds);
    for i in 0..WARMUP + rounds {
        let t0 = Instant::now();
        let e = events.emit(2)?;
        loop {
            let r = progress
                .recv_timeout(Duration::from_secs(5))?
                .ok_or("no progress from the daemon")?;
            if r.value.event_seq == e.seq {
                break;
            }
        }
        if i >= WARMUP {
            out.push(t0.elapsed());
        }
    }
    Ok(out)
}

fn uds(dir: &Path, rounds: usize) -> Result<Vec<Duration>, Box<dyn core::error::Error>> {
    let sock = dir.join("bench.sock");
    let _srv = Kill(
        Command::new(std::env::current_exe()?)
            .arg("--uds-server")
            .arg(&sock)
            .spawn()?,
    );
    let end = Instant::now() + Duration::from_secs(10);
    let mut s = loop {
        if let Ok(s) = UnixStream::connect(&sock) {
            break s;
        }
        if Instant::now() > end {
            return Err("the socket server did not start".into());
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut buf = [0u8; Progress::SIZE];
    let mut out = Vec::with_capacity(rounds);
    for i in 0..WARMUP + rounds {
        let t0 = Instant::now();
        let e = Event::new(i as u64, tp2p_ipc::now_ns(), 2);
        s.write_all(&e.to_bytes())?;
        s.read_exact(&mut buf)?;
        if Progress::from_bytes(&buf).map(|p| p.event_seq) != Some(e.seq) {
            return Err("socket reply out of order".into());
        }
        if i >= WARMUP {
            out.push(t0.elapsed());
        }
    }
    Ok(out)
}

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn core::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--uds-server") {
        return uds_server(Path::new(&args[1]));
    }
    tp2p_ipc::init_logging();
    let tp2p = PathBuf::from(
        args.first()
            .ok_or("usage: ipc_latency PATH/TO/tp2p [ROUNDS]")?,
    )
    .canonicalize()?;
    let rounds: usize = args.get(1).map_or(Ok(20_000), |r| r.parse())?;
    let dir = std::env::temp_dir().join(format!("tp2p-bench-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("config"))?;
    let cfg = dir.join("config/iceoryx2.toml");
    std::fs::write(
        &cfg,
        format!(
            "[global]\nroot-path = \"{}/iox2/\"\nprefix = \"tp2p_bench_\"\n",
            dir.display()
        ),
    )?;
    let ok = Command::new(&tp2p)
        .args([
            "compile",
            "--sequence",
            "pickup_box,open_door",
            "--events",
            "pickup_ball",
        ])
        .args(["-o", "bench.wfa"])
        .current_dir(&dir)
        .stdout(Stdio::null())
        .status()?
        .success();
    if !ok {
        return Err("tp2p compile failed".into());
    }
    let node = Node::with_config("tp2p-bench", &tp2p_ipc::config_from_file(&cfg)?)?;
    let rows = [
        (
            "iceoryx2, adaptive wait (default)",
            iceoryx(&tp2p, &dir, &node, Wait::Adaptive, rounds)?,
        ),
        (
            "iceoryx2, blocking wait",
            iceoryx(&tp2p, &dir, &node, Wait::Blocking, rounds)?,
        ),
        (
            "iceoryx2, busy poll",
            iceoryx(&tp2p, &dir, &node, Wait::BusyPoll, rounds)?,
        ),
        ("Unix socket, blocking read", uds(&dir, rounds)?),
    ];
    println!(
        "event -> progress round trip through the daemon, {rounds} rounds (after {WARMUP} warm-up)"
    );
    println!(
        "{:<36} {:>10} {:>10} {:>10}",
        "transport", "p50 µs", "p99 µs", "mean µs"
    );
    let base = percentiles(rows[3].1.clone()).0;
    let default = percentiles(rows[0].1.clone()).0;
    for (name, v) in rows {
        let (p50, p99, mean) = percentiles(v);
        println!(
            "{name:<36} {p50:>10.2} {p99:>10.2} {mean:>10.2}   p50 {:.2}x the socket",
            p50 / base
        );
    }
    println!(
        "default (adaptive) p50 / Unix socket p50 = {:.2} (target <= 1.00)",
        default / base
    );
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
