//! The paper's own numbers (Example 2, Lemma 4.4) and hand-computed cases.

#![allow(clippy::float_cmp)] // exact values are the point of these tests

use tp2p_monitor::{
    AcceptingWfa, BuildError, DenseWfa, EdgeTrigger, Event, Monitor, MonitorState, ParamError,
    Params, ScoreChange, StepError, StepKind, UnknownEvent,
};

const PICKUP_BOX: Event = Event::new(0);
const OPEN_DOOR: Event = Event::new(1);
const EPS: Event = Event::EPSILON;

fn example2() -> AcceptingWfa<8> {
    AcceptingWfa::new(
        &[PICKUP_BOX, OPEN_DOOR],
        2,
        Params::new(1.25, 0.75).unwrap(),
    )
    .unwrap()
}

#[test]
fn example2_scores() {
    let wfa = example2();
    assert_eq!(wfa.score(&[PICKUP_BOX, OPEN_DOOR]).unwrap(), 1.5625);
    assert_eq!(
        wfa.score(&[PICKUP_BOX, PICKUP_BOX, OPEN_DOOR]).unwrap(),
        1.171875
    );
    assert_eq!(wfa.max_score(), 1.5625);
    assert_eq!(wfa.n_states(), 3);
    // Hand-computed: f(open_door pickup_box) = c · p = 0.9375, f(ε) = 1.
    assert_eq!(wfa.score(&[OPEN_DOOR, PICKUP_BOX]).unwrap(), 0.9375);
    assert_eq!(wfa.score(&[]).unwrap(), 1.0);
}

#[test]
fn example2_dense_state_vectors() {
    let wfa = example2();
    let dense = DenseWfa::<f64, 3, 2>::from_accepting(&wfa).unwrap();
    let mut t = dense.start();
    assert_eq!(t.as_slice(), &[1.0, 0.0, 0.0]);
    dense.step(&mut t, PICKUP_BOX).unwrap();
    assert_eq!(t.as_slice(), &[0.0, 1.25, 0.0]);
    dense.step(&mut t, OPEN_DOOR).unwrap();
    assert_eq!(t.as_slice(), &[0.0, 0.0, 1.5625]);
    assert_eq!(dense.weight(&t), 1.5625);
    // The matrices of Def. 4.3, written out by hand for this sigma_max.
    let t_box = dense.transition(PICKUP_BOX).unwrap();
    let t_door = dense.transition(OPEN_DOOR).unwrap();
    let expect_box = [[0.0, 1.25, 0.0], [0.0, 0.75, 0.0], [0.0, 0.0, 0.75]];
    let expect_door = [[0.75, 0.0, 0.0], [0.0, 0.0, 1.25], [0.0, 0.0, 0.75]];
    for i in 0..3 {
        for j in 0..3 {
            assert_eq!(t_box[(i, j)], expect_box[i][j], "T_pickup_box[{i},{j}]");
            assert_eq!(t_door[(i, j)], expect_door[i][j], "T_open_door[{i},{j}]");
        }
    }
}

#[test]
fn example2_monitor_reports() {
    let mut m = example2().monitor();
    assert_eq!(m.last(), None);
    assert_eq!(m.expected(), Some(PICKUP_BOX));
    let s = m.step(PICKUP_BOX).unwrap();
    assert_eq!((s.kind, s.from, s.to), (StepKind::Advanced, 0, 1));
    assert_eq!(m.score(), 1.25);
    let s = m.step(PICKUP_BOX).unwrap();
    assert_eq!((s.kind, s.from, s.to), (StepKind::Deviated, 1, 1));
    assert_eq!(m.score(), 0.9375);
    assert_eq!(m.step(EPS).unwrap().kind, StepKind::Epsilon);
    assert_eq!(m.score(), 0.9375);
    assert!(!m.is_done());
    assert_eq!(m.step(OPEN_DOOR).unwrap().kind, StepKind::Advanced);
    assert!(m.is_done());
    assert_eq!(m.expected(), None);
    assert_eq!(m.progress(), 2);
    assert_eq!(m.len(), 2);
    assert_eq!(m.score(), 1.171875);
    assert!((m.log_score() - 1.171875f64.ln()).abs() < 1e-15);
    // After completion every non-ε event is off-task.
    assert_eq!(m.step(PICKUP_BOX).unwrap().kind, StepKind::Deviated);
    assert_eq!(m.progress(), 2);
    m.reset();
    assert_eq!(m.state(), MonitorState::default());
}

#[test]
fn lemma_4_4_on_all_short_words() {
    // Every ε-free word over {0, 1, 2} of length <= 6 other than sigma_max scores strictly less.
    let wfa = AcceptingWfa::<8>::new(
        &[Event::new(2), Event::new(0), Event::new(2)],
        3,
        Params::paper(),
    )
    .unwrap();
    let best = wfa.max_score();
    assert_eq!(best, 1.25f64.powi(3));
    let mut checked = 0;
    for len in 0..=6u32 {
        for code in 0..3u32.pow(len) {
            let word: Vec<Event> = (0..len)
                .map(|i| Event::new(u16::try_from(code / 3u32.pow(i) % 3).unwrap()))
                .collect();
            let f = wfa.score(&word).unwrap();
            if word == wfa.sigma_max() {
                assert_eq!(f, best);
            } else {
                assert!(f < best, "{word:?} scored {f} >= {best}");
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 1093);
}

#[test]
fn million_off_task_events_keep_sign_and_do_not_underflow_log() {
    let mut m = example2().monitor();
    for _ in 0..1_000_000 {
        assert_eq!(m.step(OPEN_DOOR).unwrap().kind, StepKind::Deviated);
    }
    assert_eq!(m.state().deviations, 1_000_000);
    assert_eq!(m.score(), 0.0, "the linear score underflows, as documented");
    let before = m.log_score();
    assert!((before - 1e6 * 0.75f64.ln()).abs() < 1e-6 * 1e6 * 0.75f64.ln().abs());
    let s = m.step(PICKUP_BOX).unwrap();
    assert_eq!(s.kind.score_change(), ScoreChange::Rose);
    assert!(m.log_score() > before);
    assert_eq!(
        ScoreChange::between(&before, &m.log_score()),
        ScoreChange::Rose
    );
}

/// The paper's Example 2 with a name outside the vocabulary kept as off-task: `Event::OTHER`
/// scores as any other deviation (`f(pickup_box OTHER open_door OTHER) = 1.25 · 0.75 · 1.25 · 0.75`).
#[test]
fn other_is_an_off_task_event_under_each_rule() {
    let mut m = example2().monitor();
    for (e, kind) in [
        (PICKUP_BOX, StepKind::Advanced),
        (Event::OTHER, StepKind::Deviated),
        (OPEN_DOOR, StepKind::Advanced),
        (Event::OTHER, StepKind::Deviated),
    ] {
        assert_eq!(m.step(e).unwrap().kind, kind);
    }
    assert_eq!(m.score(), 1.25 * 0.75 * 1.25 * 0.75);
    assert_eq!(Event::new(65_534), Event::OTHER);
    let d = DenseWfa::<f64, 3, 2>::from_accepting(&example2()).unwrap();
    assert_eq!(d.score(&[Event::OTHER]), Err(StepError::UnknownEvent));
    let known = Some(OPEN_DOOR);
    for (rule, unknown) in [
        (UnknownEvent::OffTask, Some(Event::OTHER)),
        (UnknownEvent::Ignore, Some(EPS)),
        (UnknownEvent::Error, None),
    ] {
        assert_eq!(rule.resolve(known), known);
        assert_eq!(rule.resolve(None), unknown);
        assert_eq!(rule.name().parse::<UnknownEvent>(), Ok(rule));
    }
    assert_eq!(UnknownEvent::default(), UnknownEvent::OffTask);
    assert!("offtask".parse::<UnknownEvent>().is_err());
}

/// Gymnasium's two flags as one value: terminated wins.
#[test]
fn episode_end_from_flags() {
    use tp2p_monitor::EpisodeEnd;
    assert_eq!(EpisodeEnd::from_flags(false, false), EpisodeEnd::Running);
    assert_eq!(EpisodeEnd::from_flags(true, false), EpisodeEnd::Terminated);
    assert_eq!(EpisodeEnd::from_flags(false, true), EpisodeEnd::Truncated);
    assert_eq!(EpisodeEnd::from_flags(true, true), EpisodeEnd::Terminated);
    assert!(!EpisodeEnd::Running.is_done() && EpisodeEnd::Truncated.is_done());
}

#[test]
fn unknown_events_are_errors_and_change_nothing() {
    let mut m = example2().monitor();
    m.step(PICKUP_BOX).unwrap();
    let before = m.clone();
    assert_eq!(m.step(Event::new(2)), Err(StepError::UnknownEvent));
    assert_eq!(m.step(Event::new(65_533)), Err(StepError::UnknownEvent));
    assert_eq!(m, before);
    assert_eq!(
        m.set_state(MonitorState {
            progress: 3,
            deviations: 0
        }),
        Err(StepError::InvalidState)
    );
    assert_eq!(m, before);
    m.set_state(MonitorState {
        progress: 2,
        deviations: 5,
    })
    .unwrap();
    assert!(m.is_done());
}

#[test]
fn deviation_counter_saturates() {
    let mut m: Monitor<8> = example2().monitor();
    m.set_state(MonitorState {
        progress: 0,
        deviations: u64::MAX,
    })
    .unwrap();
    m.step(OPEN_DOOR).unwrap();
    assert_eq!(m.state().deviations, u64::MAX);
    assert!(m.log_score().is_finite());
}

#[test]
fn builder_rejections() {
    let p = Params::paper();
    assert_eq!(
        AcceptingWfa::<4>::new(&[], 2, p),
        Err(BuildError::EmptySequence)
    );
    assert_eq!(
        AcceptingWfa::<4>::new(&[PICKUP_BOX], 0, p),
        Err(BuildError::NoEvents)
    );
    assert_eq!(
        AcceptingWfa::<4>::new(&[PICKUP_BOX], u16::MAX, p),
        Err(BuildError::TooManyEvents)
    );
    assert_eq!(
        AcceptingWfa::<1>::new(&[PICKUP_BOX, OPEN_DOOR], 2, p),
        Err(BuildError::SequenceTooLong)
    );
    assert_eq!(
        AcceptingWfa::<4>::new(&[PICKUP_BOX, Event::new(2)], 2, p),
        Err(BuildError::EventOutOfRange { position: 1 })
    );
    assert_eq!(
        AcceptingWfa::<4>::new(&[EPS], 2, p),
        Err(BuildError::EpsilonInSequence { position: 0 })
    );
    assert_eq!(
        DenseWfa::<f64, 2, 2>::from_accepting(&example2()),
        Err(BuildError::TooManyStates)
    );
    assert_eq!(
        DenseWfa::<f64, 3, 1>::from_accepting(&example2()),
        Err(BuildError::TooManyEvents)
    );
    for bad in [1.0, 0.5, f64::NAN, f64::INFINITY, -2.0] {
        assert_eq!(
            Params::new(bad, 0.75),
            Err(ParamError::Progress),
            "p = {bad}"
        );
    }
    for bad in [0.0, 1.0, 1.5, -0.1, f64::NAN, f64::NEG_INFINITY] {
        assert_eq!(
            Params::new(1.25, bad),
            Err(ParamError::Stationary),
            "c = {bad}"
        );
    }
}

#[test]
fn repeated_letters_in_sigma_max() {
    // sigma_max = (a, a): the dense matrix has p on both super-diagonal entries.
    let a = Event::new(0);
    let wfa = AcceptingWfa::<4>::new(&[a, a], 1, Params::paper()).unwrap();
    let dense = DenseWfa::<f64, 3, 1>::from_accepting(&wfa).unwrap();
    for word in [vec![a], vec![a, a], vec![a, a, a]] {
        assert_eq!(wfa.score(&word).unwrap(), dense.score(&word).unwrap());
    }
    assert_eq!(wfa.score(&[a, a, a]).unwrap(), 1.5625 * 0.75);
}

#[test]
fn edge_trigger_turns_levels_into_events() {
    let key = Event::new(3);
    let door = Event::new(4);
    let levels = [key, key, key, EPS, EPS, door, door, key];
    let mut edge = EdgeTrigger::new();
    let events: Vec<Event> = levels.iter().map(|&l| edge.filter(l)).collect();
    assert_eq!(events, [key, EPS, EPS, EPS, EPS, door, EPS, key]);
}

#[test]
fn deviation_counter_carries_past_32_bits() {
    let mut m: Monitor<8> = example2().monitor();
    let start = u64::from(u32::MAX) - 1;
    m.set_state(MonitorState {
        progress: 1,
        deviations: start,
    })
    .unwrap();
    for i in 1..=3 {
        m.step(PICKUP_BOX).unwrap();
        assert_eq!(m.state().deviations, start + i);
    }
    m.set_state(MonitorState {
        progress: 0,
        deviations: u64::MAX - 1,
    })
    .unwrap();
    for _ in 0..3 {
        m.step(OPEN_DOOR).unwrap();
        assert_eq!(m.state().deviations, u64::MAX);
    }
}

#[test]
fn sigma_max_filling_the_capacity() {
    let wfa = AcceptingWfa::<2>::new(&[PICKUP_BOX, OPEN_DOOR], 2, Params::paper()).unwrap();
    let mut m = wfa.monitor();
    m.run(&[PICKUP_BOX, OPEN_DOOR]).unwrap();
    assert!(m.is_done());
    assert_eq!(m.expected(), None);
    for e in [PICKUP_BOX, OPEN_DOOR] {
        assert_eq!(m.step(e).unwrap().kind, StepKind::Deviated);
    }
    assert_eq!(m.step(EPS).unwrap().kind, StepKind::Epsilon);
    assert_eq!(m.state().progress, 2);
    let mut again = wfa.monitor();
    again.set_state(m.state()).unwrap();
    assert_eq!(again.expected(), None);
    again.reset();
    assert_eq!(again, wfa.monitor());
    assert_eq!(again.expected(), Some(PICKUP_BOX));
}

#[test]
fn debug_shows_sigma_max_and_state() {
    let mut m = example2().monitor();
    m.run(&[PICKUP_BOX, PICKUP_BOX]).unwrap();
    let p = format!("{:?}", example2().params());
    assert_eq!(
        format!("{m:?}"),
        format!(
            "Monitor {{ wfa: AcceptingWfa {{ sigma_max: [Event(0), Event(1)], n_events: 2, \
             params: {p} }}, state: MonitorState {{ progress: 1, deviations: 1 }}, \
             last: Some(Deviated) }}"
        )
    );
}

#[test]
fn static_construction() {
    static TRIGGER: EdgeTrigger = EdgeTrigger::new();
    assert_eq!(TRIGGER, EdgeTrigger::default());
}

#[test]
fn types_are_send_sync() {
    fn check<T: Send + Sync>() {}
    check::<Monitor<8>>();
    check::<DenseWfa<f32, 4, 4>>();
    check::<tp2p_monitor::TaskFile<'static>>();
    check::<tp2p_monitor::LoadError>();
}
