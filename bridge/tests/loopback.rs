//! The bridge on loopback against an independent Zenoh session: progress out with the
//! contract's bytes and in order, events both ways, and no echo of forwarded events. Its own
//! iceoryx2 config (root path and prefix), so parallel runs cannot meet.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use tp2p_bridge::{BridgeConfig, endpoint, zenoh_config};
use tp2p_ipc::{Event, Node, Progress, Task, Wait};
use zenoh::Wait as _;
use zenoh::sample::Locality;

const LONG: Duration = Duration::from_secs(10);

fn ipc_config(dir: &std::path::Path) -> tp2p_ipc::Config {
    let file = dir.join("iceoryx2.toml");
    std::fs::write(
        &file,
        format!(
            "[global]\nroot-path = \"{}/iox2/\"\nprefix = \"tp2p_bridge_{}_\"\n",
            dir.display(),
            std::process::id()
        ),
    )
    .unwrap();
    tp2p_ipc::config_from_file(&file).unwrap()
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn progress(seq: u64) -> Progress {
    Progress {
        seq,
        event_seq: seq,
        stamp_ns: 1000 + seq,
        log_score: -0.25 * seq as f64,
        reward: 1.0,
        event: 1,
        progress: 1,
        length: 2,
        flags: tp2p_ipc::flags::DEVIATED,
    }
}

#[test]
#[allow(clippy::too_many_lines)]
fn progress_and_events_cross_the_bridge_without_echo() {
    tp2p_ipc::init_logging();
    let dir = tempfile::tempdir().unwrap();
    let ipc = ipc_config(dir.path());
    let task = Task::new("loopback").unwrap();
    let ep = endpoint(&format!("tcp/127.0.0.1:{}", free_port())).unwrap();
    let config = BridgeConfig {
        task: task.clone(),
        listen: vec![ep.clone()],
        connect: vec![],
        ipc: Some(ipc.clone()),
    };
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let (up_tx, up_rx) = std::sync::mpsc::channel();
        let bridge = s.spawn(|| {
            tp2p_bridge::run(&config, &stop, move |st| {
                assert!(!st.restarted);
                up_tx.send(()).unwrap();
            })
        });
        up_rx.recv_timeout(LONG).expect("bridge up");

        // The daemon's side, and the far side: a plain Zenoh session of its own.
        let node = Node::with_config("test-daemon", &ipc).unwrap();
        let progress_pub = node.progress_publisher(&task).unwrap();
        let events_sub = node.event_subscriber(&task, Wait::Blocking).unwrap();
        let mut local_events = node.event_publisher(&task).unwrap();
        let far = zenoh::open(zenoh_config(&[], &[ep]).unwrap())
            .wait()
            .unwrap();
        let far_progress = far
            .declare_subscriber(task.progress_service())
            .wait()
            .unwrap();
        let far_events = far
            .declare_subscriber(task.events_service())
            .allowed_origin(Locality::Remote)
            .wait()
            .unwrap();
        let far_pub = far
            .declare_publisher(task.events_service())
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .wait()
            .unwrap();

        // Until the far session's subscription has reached the bridge, samples may be lost:
        // send a probe until one arrives, then a stream that must arrive whole.
        let end = Instant::now() + LONG;
        let mut seq = 0;
        let first = loop {
            assert!(Instant::now() < end, "no progress crossed the bridge");
            progress_pub.send(progress(seq)).unwrap();
            seq += 1;
            if let Some(s) = far_progress
                .recv_timeout(Duration::from_millis(100))
                .unwrap()
            {
                break Progress::from_bytes(&s.payload().to_bytes()).unwrap();
            }
        };
        let mut expected = first.seq;
        assert_eq!(first, progress(expected), "the contract's bytes");
        // Drain probes still in flight.
        while let Some(s) = far_progress
            .recv_timeout(Duration::from_millis(200))
            .unwrap()
        {
            expected += 1;
            assert_eq!(
                Progress::from_bytes(&s.payload().to_bytes()),
                Some(progress(expected))
            );
        }
        assert_eq!(
            expected + 1,
            seq,
            "a probe was lost after the first arrived"
        );
        for i in 0..200 {
            progress_pub.send(progress(seq + i)).unwrap();
        }
        for i in 0..200 {
            let s = far_progress.recv_timeout(LONG).unwrap().expect("progress");
            assert_eq!(
                Progress::from_bytes(&s.payload().to_bytes()),
                Some(progress(seq + i))
            );
        }

        // Zenoh -> daemon: the event arrives with its own seq and stamp, and is not echoed.
        let e = Event::new(0, 77, 2);
        far_pub.put(e.to_bytes().to_vec()).wait().unwrap();
        let got = events_sub
            .recv_timeout(LONG)
            .unwrap()
            .expect("forwarded event");
        assert_eq!(got.value, e);
        far_pub.put(vec![1, 2, 3]).wait().unwrap(); // not an event: dropped and counted
        // Local emitter -> Zenoh (the first thing on the far events key must be this one,
        // not the echo of `e`).
        let local = local_events.emit_stamped(1, 99).unwrap();
        let s = far_events.recv_timeout(LONG).unwrap().expect("local event");
        assert_eq!(Event::from_bytes(&s.payload().to_bytes()), Some(local));
        assert!(
            far_events
                .recv_timeout(Duration::from_millis(300))
                .unwrap()
                .is_none(),
            "a forwarded event came back out"
        );

        stop.store(true, Ordering::Relaxed);
        let stats = bridge.join().unwrap().unwrap();
        assert_eq!(stats.events_in, 1);
        assert_eq!(stats.bad_events, 1);
        assert_eq!(stats.events_out, 1);
        assert!(stats.progress_out > 200);
        far.close().wait().unwrap();
    });
}
