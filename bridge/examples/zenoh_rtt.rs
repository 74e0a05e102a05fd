//! Event → progress round trips from a Rust client through `tp2p bridge` and the daemon, and a
//! plain TCP round trip (24 bytes out, 48 back) between the same hosts, for
//! `host/cli/tests/zenoh_netns.py --rust-client` (which runs it inside its two namespaces). It
//! tells the bridge's cost apart from the Python client's. Not a test: it prints
//! `latency {"times": [µs, ...], "missing": N}`.
//!
//! ```sh
//! cargo build --release -p tp2p-bridge --example zenoh_rtt
//! zenoh_rtt zenoh tcp/10.231.0.1:7447 TASK ROUNDS   # B: through the bridge
//! zenoh_rtt tcp-server 10.231.0.1:7448              # A: the TCP baseline's server
//! zenoh_rtt tcp-client 10.231.0.1:7448 ROUNDS       # B: the TCP baseline
//! zenoh_rtt zenoh-echo tcp/10.231.0.1:7449           # A: Zenoh alone (no bridge, no daemon)
//! zenoh_rtt zenoh-ping tcp/10.231.0.1:7449 ROUNDS    # B: its round trips
//! ```
//!
//! `zenoh-echo`/`zenoh-ping` are the floor any Zenoh path has here: one put each way between two
//! peers on the bridge's configuration (TCP, scouting off, low-latency transport). Every mode
//! runs with the bridge's Zenoh thread layout ([`tp2p_bridge::ZENOH_RUNTIME`]) unless
//! `ZENOH_RUNTIME` is set (e.g. to `()` for Zenoh's default).

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::time::{Duration, Instant};

use tp2p_ipc::{Event, Progress, Task};
use zenoh::Wait as _;
use zenoh::qos::CongestionControl;

type Res<T> = Result<T, Box<dyn core::error::Error + Send + Sync>>;

/// The round trips through the bridge: each event's progress, by `event_seq`.
fn zenoh(endpoint: &str, task: &str, rounds: u64) -> Res<(Vec<f64>, u64)> {
    let task = Task::new(task)?;
    let conf = tp2p_bridge::zenoh_config(&[], &[tp2p_bridge::endpoint(endpoint)?])?;
    let session = zenoh::open(conf).wait()?;
    let sub = session
        .declare_subscriber(tp2p_bridge::progress_key(&task))
        .wait()?;
    let publisher = session
        .declare_publisher(tp2p_bridge::events_key(&task))
        .congestion_control(CongestionControl::Block)
        .wait()?;
    // The declarations reach the bridge.
    std::thread::sleep(Duration::from_millis(500));
    while sub.try_recv()?.is_some() {}
    let (mut times, mut missing) = (Vec::new(), 0);
    for seq in 0..rounds {
        let t0 = Instant::now();
        let e = Event::new(seq, tp2p_ipc::now_ns(), u16::try_from(seq % 3)?);
        publisher.put(e.to_bytes().to_vec()).wait()?;
        loop {
            let Some(s) = sub.recv_timeout(Duration::from_secs(2))? else {
                missing += 1;
                break;
            };
            let p = Progress::from_bytes(&s.payload().to_bytes()).ok_or("not a progress")?;
            if p.event_seq == e.seq && p.event == e.event {
                times.push(t0.elapsed().as_secs_f64() * 1e6);
                break;
            }
        }
    }
    session.close().wait()?;
    Ok((times, missing))
}

/// Zenoh alone, side A: listens on `endpoint` and answers every `ping` with a `pong` of the
/// progress sample's size, from inside Zenoh's receive callback (as the bridge forwards).
fn zenoh_echo(endpoint: &str) -> Res<()> {
    let conf = tp2p_bridge::zenoh_config(&[tp2p_bridge::endpoint(endpoint)?], &[])?;
    let session = zenoh::open(conf).wait()?;
    let publisher = session
        .declare_publisher("tp2p-rtt/pong")
        .congestion_control(CongestionControl::Block)
        .wait()?;
    let _sub = session
        .declare_subscriber("tp2p-rtt/ping")
        .callback(move |_| {
            let _ = publisher.put(vec![0u8; Progress::SIZE]).wait();
        })
        .wait()?;
    println!("listening");
    loop {
        std::thread::park();
    }
}

/// Zenoh alone, side B: `rounds` pings (an event's size), each timed to its pong; the pong's
/// callback raises a flag the caller spins on (no channel, no wake-up on this side).
fn zenoh_ping(endpoint: &str, rounds: u64) -> Res<(Vec<f64>, u64)> {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicU64, Ordering};
    let conf = tp2p_bridge::zenoh_config(&[], &[tp2p_bridge::endpoint(endpoint)?])?;
    let session = zenoh::open(conf).wait()?;
    let pongs = Arc::new(AtomicU64::new(0));
    let seen = Arc::clone(&pongs);
    let _sub = session
        .declare_subscriber("tp2p-rtt/pong")
        .callback(move |_| {
            seen.fetch_add(1, Ordering::Release);
        })
        .wait()?;
    let publisher = session
        .declare_publisher("tp2p-rtt/ping")
        .congestion_control(CongestionControl::Block)
        .wait()?;
    std::thread::sleep(Duration::from_millis(500));
    let (mut times, mut missing) = (Vec::new(), 0);
    for _ in 0..rounds {
        let before = pongs.load(Ordering::Acquire);
        let t0 = Instant::now();
        publisher.put(vec![0u8; Event::SIZE]).wait()?;
        loop {
            if pongs.load(Ordering::Acquire) != before {
                times.push(t0.elapsed().as_secs_f64() * 1e6);
                break;
            }
            if t0.elapsed() > Duration::from_secs(2) {
                missing += 1;
                break;
            }
            std::hint::spin_loop();
        }
    }
    session.close().wait()?;
    Ok((times, missing))
}

fn tcp_server(addr: &str) -> Res<()> {
    let listener = TcpListener::bind(addr)?;
    println!("listening");
    let (mut s, _) = listener.accept()?;
    s.set_nodelay(true)?;
    let mut buf = [0u8; Event::SIZE];
    let reply = [0u8; Progress::SIZE];
    while s.read_exact(&mut buf).is_ok() {
        s.write_all(&reply)?;
    }
    Ok(())
}

fn tcp_client(addr: &str, rounds: u64) -> Res<Vec<f64>> {
    let mut s = TcpStream::connect(addr)?;
    s.set_nodelay(true)?;
    let (msg, mut buf) = ([0u8; Event::SIZE], [0u8; Progress::SIZE]);
    let mut times = Vec::new();
    for _ in 0..rounds {
        let t0 = Instant::now();
        s.write_all(&msg)?;
        s.read_exact(&mut buf)?;
        times.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    Ok(times)
}

#[allow(clippy::print_stdout)]
fn print(times: &[f64], missing: u64) {
    let list: Vec<String> = times.iter().map(|t| format!("{t:.2}")).collect();
    println!(
        "latency {{\"times\": [{}], \"missing\": {missing}}}",
        list.join(",")
    );
}

fn main() -> Res<()> {
    // The bridge's Zenoh thread layout, unless the environment names one (as `tp2p bridge`).
    if std::env::var_os(tp2p_bridge::ZENOH_RUNTIME_ENV).is_none() {
        // SAFETY: no other thread exists yet.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var(tp2p_bridge::ZENOH_RUNTIME_ENV, tp2p_bridge::ZENOH_RUNTIME);
        }
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| args.get(i).map(String::as_str).ok_or("missing argument");
    match arg(0)? {
        "zenoh" => {
            let (times, missing) = zenoh(arg(1)?, arg(2)?, arg(3)?.parse()?)?;
            print(&times, missing);
        }
        "zenoh-echo" => zenoh_echo(arg(1)?)?,
        "zenoh-ping" => {
            let (times, missing) = zenoh_ping(arg(1)?, arg(2)?.parse()?)?;
            print(&times, missing);
        }
        "tcp-server" => tcp_server(arg(1)?)?,
        "tcp-client" => print(&tcp_client(arg(1)?, arg(2)?.parse()?)?, 0),
        _ => {
            return Err(
                "usage: zenoh_rtt zenoh|zenoh-echo|zenoh-ping|tcp-server|tcp-client ...".into(),
            );
        }
    }
    Ok(())
}
