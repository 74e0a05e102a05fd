//! A task and an event stream from the fuzzer: the compiled monitor never panics and agrees
//! with the dense reference on every prefix.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tp2p_monitor::{AcceptingWfa, DenseWfa, Event, Params};

fuzz_target!(|data: &[u8]| {
    let Some((&head, rest)) = data.split_first() else {
        return;
    };
    let n_events = u16::from(head % 7) + 1;
    let len = usize::from(head >> 5) + 1; // 1..=8
    if rest.len() < len {
        return;
    }
    let (seq, word) = rest.split_at(len);
    let seq: Vec<Event> = seq.iter().map(|&b| Event::new(u16::from(b) % n_events)).collect();
    let Ok(wfa) = AcceptingWfa::<8>::new(&seq, n_events, Params::paper()) else {
        return;
    };
    let dense = DenseWfa::<f64, 9, 7>::from_accepting(&wfa).expect("fits");
    let mut m = wfa.monitor();
    let mut t = dense.start();
    for &b in word {
        // 0xFF is ε; ids beyond the alphabet must be refused without a change.
        let e = if b == 0xFF { Event::EPSILON } else { Event::new(u16::from(b % 9)) };
        let before = m.clone();
        match m.step(e) {
            Ok(_) => dense.step(&mut t, e).expect("dense accepts what the monitor accepts"),
            Err(_) => {
                assert_eq!(m, before);
                assert!(dense.step(&mut t, e).is_err());
                continue;
            }
        }
        let s = m.score();
        let d = dense.weight(&t);
        assert!((s - d).abs() <= 1e-12 * s.max(f64::MIN_POSITIVE), "{s} vs {d}");
    }
});
