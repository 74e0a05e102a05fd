//! Properties: compiled monitor ≡ dense reference, Lemma 4.4, ε is the identity, round trips,
//! arbitrary bytes never panic, shaping telescopes.

#![allow(clippy::float_cmp)] // exact values are the point of these tests

use proptest::prelude::*;
use tp2p_monitor::{
    AcceptingWfa, DenseWfa, EdgeTrigger, EpisodeEnd, Event, MonitorState, Params, RewardShaper,
    ScoreChange, Step, StepError, StepKind, TaskFile,
};

const K: u16 = 5; // alphabet size used by the generators
const N: usize = 10; // dense capacity: |sigma_max| <= 9

fn event() -> impl Strategy<Value = Event> {
    (0..K).prop_map(Event::new)
}

fn event_or_eps() -> impl Strategy<Value = Event> {
    prop_oneof![4 => event(), 1 => Just(Event::EPSILON)]
}

fn params() -> impl Strategy<Value = Params> {
    (1.0001f64..4.0, 0.01f64..0.9999).prop_map(|(p, c)| Params::new(p, c).unwrap())
}

fn task() -> impl Strategy<Value = AcceptingWfa<16>> {
    (prop::collection::vec(event(), 1..N), params())
        .prop_map(|(s, p)| AcceptingWfa::new(&s, K, p).unwrap())
}

/// Words that are often close to sigma_max: random edits of it, or fully random words.
fn word_for(sigma: Vec<Event>) -> impl Strategy<Value = Vec<Event>> {
    prop_oneof![
        prop::collection::vec(event_or_eps(), 0..30),
        (
            Just(sigma),
            prop::collection::vec((0usize..12, event_or_eps(), 0u8..3), 0..4)
        )
            .prop_map(|(mut w, edits)| {
                for (at, e, op) in edits {
                    let at = at.min(w.len());
                    match op {
                        0 => w.insert(at, e),
                        1 if at < w.len() => {
                            w.remove(at);
                        }
                        _ if at < w.len() => w[at] = e,
                        _ => w.push(e),
                    }
                }
                w
            }),
    ]
}

fn task_and_word() -> impl Strategy<Value = (AcceptingWfa<16>, Vec<Event>)> {
    task().prop_flat_map(|t| {
        let w = word_for(t.sigma_max().to_vec());
        (Just(t), w)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// The O(1) monitor and the dense matrices of Def. 4.3 agree on every prefix of every word:
    /// same score, and the dense state is the monitor's weight on basis vector e_k.
    #[test]
    fn compiled_equals_dense((wfa, word) in task_and_word()) {
        let dense = DenseWfa::<f64, N, { K as usize }>::from_accepting(&wfa).unwrap();
        let mut m = wfa.monitor();
        let mut t = dense.start();
        for &e in &word {
            let step = m.step(e).unwrap();
            let before = dense.weight(&t);
            dense.step(&mut t, e).unwrap();
            let after = dense.weight(&t);
            let s = m.score();
            prop_assert!((after - s).abs() <= 1e-12 * s.max(1e-300), "{after} vs {s}");
            for (i, &x) in t.iter().enumerate() {
                if i == usize::from(m.progress()) {
                    prop_assert!((x - s).abs() <= 1e-12 * s.max(1e-300));
                } else {
                    prop_assert_eq!(x, 0.0);
                }
            }
            prop_assert_eq!(step.kind.score_change(), ScoreChange::between(&before, &after));
        }
    }

    /// Lemma 4.4: f(sigma_max) = p^n, and every other ε-free word scores strictly less.
    #[test]
    fn sigma_max_is_the_unique_maximum((wfa, word) in task_and_word()) {
        let word: Vec<Event> = word.into_iter().filter(|e| !e.is_epsilon()).collect();
        let f = wfa.log_score(&word).unwrap();
        let best = wfa.log_score(wfa.sigma_max()).unwrap();
        prop_assert!((wfa.score(wfa.sigma_max()).unwrap() - wfa.max_score()).abs()
            <= 1e-12 * wfa.max_score());
        if word == wfa.sigma_max() {
            prop_assert_eq!(f, best);
        } else {
            prop_assert!(f < best);
        }
    }

    /// ε changes nothing: removing every ε gives the same state and score.
    #[test]
    fn epsilon_is_the_identity((wfa, word) in task_and_word()) {
        let mut with = wfa.monitor();
        let mut without = wfa.monitor();
        for &e in &word {
            let before = with.state();
            let s = with.step(e).unwrap();
            if e.is_epsilon() {
                prop_assert_eq!(s.kind, StepKind::Epsilon);
                prop_assert_eq!(with.state(), before);
            } else {
                without.step(e).unwrap();
            }
        }
        prop_assert_eq!(with.state(), without.state());
    }

    /// `Monitor::step` is the textbook step on `(k, m)`: a reference written from Def. 4.3
    /// (ε, then `sigma_max[k]`, then the alphabet or [`Event::OTHER`], else an error that
    /// changes nothing; `m` saturating), from any state, with unknown ids, and with
    /// `sigma_max` filling the capacity.
    #[test]
    fn step_matches_the_reference(
        (sigma, word) in (1usize..=4).prop_flat_map(|n| (
            prop::collection::vec(event(), n),
            prop::collection::vec(prop_oneof![
                6 => event_or_eps(),
                1 => (K..=u16::MAX).prop_map(Event::new),
                1 => Just(Event::OTHER),
            ], 0..40),
        )),
        k0 in 0u16..=4,
        m0 in prop_oneof![Just(0u64), Just(u64::from(u32::MAX) - 2), Just((7u64 << 32) - 1), Just(u64::MAX - 1), Just(u64::MAX), any::<u64>()],
    ) {
        // Capacity 4: a 4-event sigma_max fills it.
        let wfa = AcceptingWfa::<4>::new(&sigma, K, Params::paper()).unwrap();
        let mut m = wfa.monitor();
        let k0 = k0.min(wfa.len());
        m.set_state(MonitorState { progress: k0, deviations: m0 }).unwrap();
        let (mut k, mut dev) = (k0, m0);
        let mut last = None;
        for &e in &word {
            let want = if e.is_epsilon() {
                Ok(Step { kind: StepKind::Epsilon, from: k, to: k })
            } else if sigma.get(usize::from(k)) == Some(&e) {
                Ok(Step { kind: StepKind::Advanced, from: k, to: k + 1 })
            } else if e.id() < K || e.is_other() {
                // `Event::OTHER` is a name outside the vocabulary kept as off-task: it deviates.
                Ok(Step { kind: StepKind::Deviated, from: k, to: k })
            } else {
                Err(StepError::UnknownEvent)
            };
            prop_assert_eq!(m.step(e), want);
            if let Ok(s) = want {
                k = s.to;
                if s.kind == StepKind::Deviated {
                    dev = dev.saturating_add(1);
                }
                last = Some(s.kind);
            }
            prop_assert_eq!(m.state(), MonitorState { progress: k, deviations: dev });
            prop_assert_eq!(m.last(), last);
            prop_assert_eq!(m.expected(), sigma.get(usize::from(k)).copied());
            prop_assert_eq!(m.is_done(), usize::from(k) == sigma.len());
            // Equality is on (automaton, state, last step), however the state was reached.
            let mut same = wfa.monitor();
            same.set_state(m.state()).unwrap();
            prop_assert_eq!(same.state(), m.state());
            if last.is_none() {
                prop_assert_eq!(&same, &m);
            }
        }
    }

    /// load(store(x)) == x, and the encoded size is within the advertised bound.
    #[test]
    fn store_load_round_trip(wfa in task(), names in prop::collection::hash_set("[a-z_]{1,12}", K as usize)) {
        let names: Vec<String> = names.into_iter().collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let task = TaskFile::<16, 8>::new(&refs, wfa).unwrap();
        let mut buf = vec![0u8; task.encoded_len_bound()];
        let bytes = task.store(&mut buf).unwrap().to_vec();
        let back = TaskFile::<16, 8>::load(&bytes).unwrap();
        prop_assert_eq!(back, task);
    }

    /// Arbitrary bytes, with or without a valid magic, never panic.
    #[test]
    fn arbitrary_bytes_never_panic(mut bytes in prop::collection::vec(any::<u8>(), 0..200), magic in any::<bool>()) {
        if magic && bytes.len() >= 6 {
            bytes[..6].copy_from_slice(b"TP2P\x01\x00");
        }
        let _ = TaskFile::<16, 16>::load(&bytes);
        let _ = TaskFile::<1, 1>::load(&bytes);
    }

    /// Corrupting one byte of a valid file either fails to load or loads a valid task.
    #[test]
    fn corrupted_files_never_panic(wfa in task(), at in any::<prop::sample::Index>(), x in any::<u8>()) {
        let task = TaskFile::<16, 8>::new(&["a", "b", "c", "d", "e"], wfa).unwrap();
        let mut buf = [0u8; 256];
        let mut bytes = task.store(&mut buf).unwrap().to_vec();
        let i = at.index(bytes.len());
        bytes[i] = x;
        if let Ok(t) = TaskFile::<16, 8>::load(&bytes) {
            let mut m = t.monitor();
            for e in 0..K {
                let _ = m.step(Event::new(e));
            }
        }
    }

    /// Potential-based shaping telescopes: Σ γ^t F_t = γ^T Φ(s_T) − Φ(s_0), which is 0 when the
    /// last step is terminal (Φ = 0 there) and the run starts at progress 0.
    #[test]
    fn potential_shaping_telescopes((wfa, word) in task_and_word(), gamma in 0.5f64..=1.0) {
        let shaper = RewardShaper::potential(gamma, 10.0).unwrap();
        let mut m = wfa.monitor();
        let mut total = 0.0;
        let mut discount = 1.0;
        let word: Vec<Event> = word.into_iter().chain([Event::EPSILON]).collect();
        for (t, &e) in word.iter().enumerate() {
            let step = m.step(e).unwrap();
            let end = if t + 1 == word.len() { EpisodeEnd::Terminated } else { EpisodeEnd::Running };
            total += discount * shaper.reward(0.0, &step, m.len(), end).shaping;
            discount *= gamma;
        }
        prop_assert!(total.abs() < 1e-9, "{total}");
    }

    /// Cut off by a time limit instead, the sum is γ^T Φ(k_T) − Φ(k_0): the potential of the
    /// state the run was cut off in stays, for the learner's bootstrap to balance.
    #[test]
    fn potential_shaping_at_a_time_out_keeps_the_last_potential((wfa, word) in task_and_word(), gamma in 0.5f64..=1.0) {
        let shaper = RewardShaper::potential(gamma, 10.0).unwrap();
        let mut m = wfa.monitor();
        let (mut total, mut discount) = (0.0, 1.0);
        for (t, &e) in word.iter().enumerate() {
            let step = m.step(e).unwrap();
            let end = if t + 1 == word.len() { EpisodeEnd::Truncated } else { EpisodeEnd::Running };
            total += discount * shaper.reward(0.0, &step, m.len(), end).shaping;
            discount *= gamma;
        }
        let k = f64::from(m.state().progress);
        let want = if m.is_empty() { 0.0 } else { discount * 10.0 * k / f64::from(m.len()) };
        prop_assert!((total - want).abs() < 1e-9, "{total} vs {want}");
    }

    /// `Event::OTHER` is a deviation for every task, exactly as an alphabet event that is not
    /// the expected one: same kind, same score as the dense reference reading that event.
    #[test]
    fn other_deviates_like_an_off_task_letter((wfa, word) in task_and_word()) {
        let mut m = wfa.monitor();
        for &e in &word {
            m.step(e).unwrap();
        }
        let before = m.log_score();
        let s = m.step(Event::OTHER).unwrap();
        prop_assert_eq!(s.kind, StepKind::Deviated);
        prop_assert_eq!((s.from, s.to), (m.state().progress, m.state().progress));
        let c = wfa.params().stationary().ln();
        prop_assert!((m.log_score() - (before + c)).abs() < 1e-9);
        prop_assert_eq!(wfa.next(s.from, Event::OTHER), Ok((s.from, StepKind::Deviated)));
    }

    /// Def. 4.7 pays r_p per advance and r_c per deviation, nothing for ε.
    #[test]
    fn paper_shaping_counts_events((wfa, word) in task_and_word(), r_p in 0.0f64..5.0, r_c in 0.0f64..5.0) {
        let shaper = RewardShaper::paper(r_p, r_c).unwrap();
        let mut m = wfa.monitor();
        let mut total = 0.0;
        for &e in &word {
            let step = m.step(e).unwrap();
            let r = shaper.reward(1.0, &step, m.len(), EpisodeEnd::Running);
            prop_assert_eq!(r.env, 1.0);
            total += r.shaping;
        }
        let expect = f64::from(m.progress()) * r_p - m.state().deviations as f64 * r_c;
        prop_assert!((total - expect).abs() < 1e-9);
    }

    /// The edge trigger emits exactly the first step of each run of equal labels.
    #[test]
    fn edge_trigger_is_run_length_dedupe(levels in prop::collection::vec(event_or_eps(), 0..50)) {
        let mut edge = EdgeTrigger::new();
        let mut prev = Event::EPSILON;
        for &l in &levels {
            let expect = if l == prev { Event::EPSILON } else { l };
            prop_assert_eq!(edge.filter(l), expect);
            prev = l;
        }
    }
}

#[test]
fn shaper_rejects_bad_constants() {
    use tp2p_monitor::ShapeError;
    assert_eq!(RewardShaper::paper(-1.0, 0.0), Err(ShapeError::Bonus));
    assert_eq!(RewardShaper::paper(1.0, f64::NAN), Err(ShapeError::Bonus));
    assert_eq!(RewardShaper::potential(0.0, 1.0), Err(ShapeError::Gamma));
    assert_eq!(RewardShaper::potential(1.1, 1.0), Err(ShapeError::Gamma));
    assert_eq!(
        RewardShaper::potential(f64::NAN, 1.0),
        Err(ShapeError::Gamma)
    );
    assert_eq!(
        RewardShaper::potential(0.9, f64::INFINITY),
        Err(ShapeError::Scale)
    );
    let s = RewardShaper::potential(0.9, 1.0).unwrap();
    assert_eq!(s.reward_for_change(1.0, ScoreChange::Rose), None);
    let s = RewardShaper::paper(2.0, 0.5).unwrap();
    let r = s.reward_for_change(1.0, ScoreChange::Fell).unwrap();
    assert_eq!((r.env, r.shaping, r.total()), (1.0, -0.5, 0.5));
}
