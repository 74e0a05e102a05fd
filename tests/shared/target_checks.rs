//! The checks that run both on the host (`tests/tests/target_checks.rs`) and on Cortex-M
//! boards under QEMU (`tests/embedded/tests/on_target.rs`, via `scripts/embedded-check`):
//! one file, included by both with `#[path]`, so the two cannot drift.
//!
//! `no_std`, no allocation, no dependencies beyond tp2p-monitor and nalgebra (for the dense
//! WFA's row vector type): each check returns
//! `Err(what)` naming the first expectation that failed. The reference values are the paper's
//! Example 2 (Def. 4.3 with p = 1.25, c = 0.75) and the dense WFA (Def. 4.2), an independent
//! matrix implementation of the same automaton.

#![allow(clippy::float_cmp)] // exact binary fractions are the point
#![allow(dead_code)] // each includer uses its own subset of the constants
#![allow(clippy::bool_comparison)] // see ensure!

use tp2p_monitor::{
    AcceptingWfa, BuildError, DenseWfa, EdgeTrigger, EpisodeEnd, Event, LoadError, Monitor,
    MonitorState, ParamError, Params, RewardShaper, RisingEdges, ScoreChange, ShapeError,
    StepError, StepKind, TaskFile,
};

/// The task file the host compiles for these checks (`scripts/embedded-check` runs
/// `tp2p compile --sequence <HOST_SEQUENCE> --events <HOST_EXTRA> --progress 1.5
/// --stationary 0.5`; the host test calls the same library function).
pub(crate) const HOST_SEQUENCE: [&str; 5] = [
    "pickup_key",
    "open_door",
    "close_door",
    "drop_key",
    "pickup_box",
];
/// Off-task events the host adds to the vocabulary.
pub(crate) const HOST_EXTRA: [&str; 2] = ["pickup_ball", "drop_box"];
/// Progress factor of the host-compiled task.
pub(crate) const HOST_PROGRESS: f64 = 1.5;
/// Stationary factor of the host-compiled task.
pub(crate) const HOST_STATIONARY: f64 = 0.5;

/// What the checks read: the committed golden file and a file the host compiled just now.
pub(crate) struct Inputs<'a> {
    /// `docs/example2.wfa`, the paper's Example 2 (golden bytes of docs/format.md).
    pub(crate) golden: &'a [u8],
    /// The output of `tp2p compile` for [`HOST_SEQUENCE`] and [`HOST_EXTRA`].
    pub(crate) host: &'a [u8],
}

/// A check's result: `Err` names the expectation that failed.
pub(crate) type Outcome = Result<(), &'static str>;

/// A named check.
pub(crate) type Check = (&'static str, fn(&Inputs<'_>) -> Outcome);

/// Every check, by name.
pub(crate) const CHECKS: &[Check] = &[
    ("example2_scores", example2_scores),
    ("example2_monitor_and_dense_states", example2_states),
    ("golden_file_round_trip", golden_round_trip),
    (
        "example2_compiled_equals_dense_all_words_len_le_8",
        example2_all_words,
    ),
    ("host_file_loads", host_file_loads),
    (
        "host_file_compiled_equals_dense_all_words_len_le_5",
        host_all_words,
    ),
    ("corrupted_bytes_each_load_error", corrupted_each_error),
    ("corrupted_bytes_never_panic", corrupted_never_panic),
    ("step_errors_change_nothing", step_errors),
    ("builder_and_param_rejections", builder_rejections),
    ("reward_shaper_paper_def_4_7", shaper_paper),
    ("reward_shaper_potential", shaper_potential),
    ("reward_shaper_rejections", shaper_rejections),
    ("edge_triggers", edge_triggers),
];

macro_rules! ensure {
    ($cond:expr, $what:expr) => {
        // `== false`, not `!`, so that clippy does not ask for `partial_cmp` on every float
        // comparison; a NaN fails the check either way.
        if ($cond) == false {
            return Err($what);
        }
    };
}

const PICKUP_BOX: Event = Event::new(0);
const OPEN_DOOR: Event = Event::new(1);
const EPS: Event = Event::EPSILON;

fn load(bytes: &[u8]) -> Result<TaskFile<'_, 8, 8>, &'static str> {
    TaskFile::load(bytes).map_err(|_| "task file did not load")
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(1.0)
}

fn example2_scores(inp: &Inputs<'_>) -> Outcome {
    let task = load(inp.golden)?;
    ensure!(
        task.vocabulary() == ["pickup_box", "open_door"],
        "vocabulary"
    );
    ensure!(
        task.event("pickup_box") == Some(PICKUP_BOX),
        "pickup_box id"
    );
    ensure!(task.event("open_door") == Some(OPEN_DOOR), "open_door id");
    let wfa = task.wfa();
    ensure!(wfa.params().progress() == 1.25, "p = 1.25");
    ensure!(wfa.params().stationary() == 0.75, "c = 0.75");
    ensure!(wfa.sigma_max() == [PICKUP_BOX, OPEN_DOOR], "sigma_max");
    ensure!(wfa.n_states() == 3, "n + 1 = 3 states");
    let f = |w: &[Event]| wfa.score(w).map_err(|_| "score refused a known event");
    ensure!(
        f(&[PICKUP_BOX, OPEN_DOOR])? == 1.5625,
        "f(sigma_max) = 1.5625"
    );
    ensure!(
        f(&[PICKUP_BOX, PICKUP_BOX, OPEN_DOOR])? == 1.171875,
        "f(pickup_box pickup_box open_door) = 1.171875"
    );
    ensure!(wfa.max_score() == 1.5625, "max_score = p^n (Lemma 4.4)");
    ensure!(
        f(&[OPEN_DOOR, PICKUP_BOX])? == 0.9375,
        "f(open_door pickup_box) = c p"
    );
    ensure!(f(&[])? == 1.0, "f(empty word) = 1");
    ensure!(f(&[EPS, EPS])? == 1.0, "f(eps eps) = 1");
    let ln = wfa
        .log_score(&[PICKUP_BOX, PICKUP_BOX, OPEN_DOOR])
        .map_err(|_| "log_score refused")?;
    // 2 ln 1.25 + ln 0.75, from the Params' own logarithms.
    let p = wfa.params();
    ensure!(
        close(ln, 2.0 * p.ln_progress() + p.ln_stationary()),
        "log f = k ln p + m ln c"
    );
    ensure!(close(p.ln_progress(), 0.22314355131420976), "ln 1.25");
    ensure!(close(p.ln_stationary(), -0.2876820724517809), "ln 0.75");
    Ok(())
}

fn example2_states(inp: &Inputs<'_>) -> Outcome {
    let task = load(inp.golden)?;
    let dense = DenseWfa::<f64, 3, 2>::from_accepting(task.wfa()).map_err(|_| "dense build")?;
    // The matrices of Def. 4.3 for this sigma_max, written out by hand.
    let expect_box = [[0.0, 1.25, 0.0], [0.0, 0.75, 0.0], [0.0, 0.0, 0.75]];
    let expect_door = [[0.75, 0.0, 0.0], [0.0, 0.0, 1.25], [0.0, 0.0, 0.75]];
    let t_box = dense.transition(PICKUP_BOX).ok_or("T_pickup_box")?;
    let t_door = dense.transition(OPEN_DOOR).ok_or("T_open_door")?;
    for (i, (row_box, row_door)) in expect_box.iter().zip(&expect_door).enumerate() {
        for (j, (&b, &d)) in row_box.iter().zip(row_door).enumerate() {
            ensure!(t_box[(i, j)] == b, "T_pickup_box entry");
            ensure!(t_door[(i, j)] == d, "T_open_door entry");
        }
    }
    ensure!(dense.transition(EPS).is_none(), "T_eps is implicit");

    let mut m = task.monitor();
    let mut t = dense.start();
    ensure!(t.as_slice() == [1.0, 0.0, 0.0], "t0 = e_0");
    ensure!(
        m.last().is_none() && m.expected() == Some(PICKUP_BOX),
        "initial report"
    );
    // (event, kind, from, to, dense state after, score after)
    let script: [(Event, StepKind, u16, u16, [f64; 3], f64); 5] = [
        (PICKUP_BOX, StepKind::Advanced, 0, 1, [0.0, 1.25, 0.0], 1.25),
        (
            PICKUP_BOX,
            StepKind::Deviated,
            1,
            1,
            [0.0, 0.9375, 0.0],
            0.9375,
        ),
        (EPS, StepKind::Epsilon, 1, 1, [0.0, 0.9375, 0.0], 0.9375),
        (
            OPEN_DOOR,
            StepKind::Advanced,
            1,
            2,
            [0.0, 0.0, 1.171875],
            1.171875,
        ),
        (
            PICKUP_BOX,
            StepKind::Deviated,
            2,
            2,
            [0.0, 0.0, 0.87890625],
            0.87890625,
        ),
    ];
    for (i, &(e, kind, from, to, state, score)) in script.iter().enumerate() {
        let s = m.step(e).map_err(|_| "step refused a known event")?;
        ensure!(
            s.kind == kind && s.from == from && s.to == to,
            "Step{kind,from,to}"
        );
        ensure!(m.last() == Some(kind), "last()");
        dense.step(&mut t, e).map_err(|_| "dense step refused")?;
        ensure!(t.as_slice() == state, "dense state vector");
        ensure!(
            m.score() == score && dense.weight(&t) == score,
            "score after step"
        );
        if i == 3 {
            ensure!(
                m.is_done() && m.expected().is_none(),
                "done after sigma_max"
            );
            ensure!(m.progress() == 2 && m.len() == 2, "progress 2 of 2");
        }
    }
    ensure!(
        m.state()
            == MonitorState {
                progress: 2,
                deviations: 2
            },
        "state (k, m) = (2, 2)"
    );
    m.reset();
    ensure!(
        m.state() == MonitorState::default() && m.last().is_none(),
        "reset"
    );
    Ok(())
}

fn golden_round_trip(inp: &Inputs<'_>) -> Outcome {
    let task = load(inp.golden)?;
    let wfa = AcceptingWfa::<8>::new(&[PICKUP_BOX, OPEN_DOOR], 2, Params::paper())
        .map_err(|_| "build example 2")?;
    let built = TaskFile::<8, 8>::new(&["pickup_box", "open_door"], wfa).map_err(|_| "task new")?;
    ensure!(built == task, "loaded file equals the task built in code");
    let mut buf = [0u8; 128];
    let stored = task.store(&mut buf).map_err(|_| "store")?;
    ensure!(*stored == *inp.golden, "store writes the golden bytes");
    ensure!(
        inp.golden.len() <= task.encoded_len_bound(),
        "encoded_len_bound"
    );
    let mut small = [0u8; 48];
    for len in 0..inp.golden.len().min(small.len()) {
        ensure!(
            task.store(small.get_mut(..len).ok_or("slice")?).is_err(),
            "store into a short buffer is an error"
        );
    }
    Ok(())
}

/// Walks every word over `alphabet` (ε included) up to `depth` events, stepping the compiled
/// monitor, a dense f64 WFA and a dense f32 WFA side by side from the shared prefix. At every
/// word: equal scores (exact in f64), the step's kind agrees with the dense score's direction,
/// and Lemma 4.4 (only `sigma_max` reaches `p^n`). Returns the number of words checked.
struct Walk<'w, const L: usize, const N: usize, const K: usize> {
    wfa: &'w AcceptingWfa<L>,
    d64: DenseWfa<f64, N, K>,
    d32: DenseWfa<f32, N, K>,
    alphabet: &'w [Event],
    word: [Event; 8],
    words: u32,
}

impl<const L: usize, const N: usize, const K: usize> Walk<'_, L, N, K> {
    fn visit(
        &mut self,
        len: usize,
        eps_free: usize,
        m: &Monitor<L>,
        t64: nalgebra::RowSVector<f64, N>,
        t32: nalgebra::RowSVector<f32, N>,
        depth: usize,
    ) -> Outcome {
        self.words += 1;
        let f = self.d64.weight(&t64);
        ensure!(m.score() == f, "compiled score == dense f64 score");
        let f32_ = f64::from(self.d32.weight(&t32));
        ensure!((f32_ - f).abs() <= 1e-5 * f, "dense f32 agrees with f64");
        let best = self.wfa.max_score();
        let word = self.word.get(..eps_free).ok_or("word buffer")?;
        if word == self.wfa.sigma_max() {
            ensure!(f == best, "f(sigma_max) = p^n");
        } else {
            ensure!(f < best, "Lemma 4.4: every other word scores below p^n");
        }
        if len == depth {
            return Ok(());
        }
        for &e in self.alphabet {
            let mut m2 = m.clone();
            let s = m2.step(e).map_err(|_| "step refused a known event")?;
            let (mut u64_, mut u32_) = (t64, t32);
            self.d64.step(&mut u64_, e).map_err(|_| "dense step")?;
            self.d32.step(&mut u32_, e).map_err(|_| "dense step")?;
            let change = ScoreChange::between(&f, &self.d64.weight(&u64_));
            ensure!(
                s.kind.score_change() == change,
                "step kind matches dense score change"
            );
            let mut next = eps_free;
            if !e.is_epsilon() {
                *self.word.get_mut(eps_free).ok_or("word buffer")? = e;
                next += 1;
            }
            self.visit(len + 1, next, &m2, u64_, u32_, depth)?;
        }
        Ok(())
    }
}

fn all_words<const L: usize, const N: usize, const K: usize>(
    wfa: &AcceptingWfa<L>,
    alphabet: &[Event],
    depth: usize,
) -> Result<u32, &'static str> {
    let d64 = DenseWfa::<f64, N, K>::from_accepting(wfa).map_err(|_| "dense f64 build")?;
    let d32 = DenseWfa::<f32, N, K>::from_accepting(wfa).map_err(|_| "dense f32 build")?;
    let (t64, t32) = (d64.start(), d32.start());
    let mut walk = Walk {
        wfa,
        d64,
        d32,
        alphabet,
        word: [EPS; 8],
        words: 0,
    };
    walk.visit(0, 0, &wfa.monitor(), t64, t32, depth)?;
    Ok(walk.words)
}

/// `1 + a + a² + … + a^depth`: the number of words the walk must visit.
fn word_count(a: u32, depth: u32) -> u32 {
    (0..=depth).map(|d| a.pow(d)).sum()
}

fn example2_all_words(inp: &Inputs<'_>) -> Outcome {
    let task = load(inp.golden)?;
    let words = all_words::<8, 3, 2>(task.wfa(), &[PICKUP_BOX, OPEN_DOOR, EPS], 8)?;
    ensure!(words == word_count(3, 8), "walked every word");
    Ok(())
}

fn host_ids(task: &TaskFile<'_, 8, 8>) -> Result<[Event; 8], &'static str> {
    let mut ids = [EPS; 8];
    for (slot, name) in ids.iter_mut().zip(HOST_SEQUENCE.iter().chain(&HOST_EXTRA)) {
        *slot = task.event(name).ok_or("host file lacks an event name")?;
    }
    Ok(ids)
}

fn host_file_loads(inp: &Inputs<'_>) -> Outcome {
    let task = load(inp.host)?;
    ensure!(task.vocabulary().len() == 7, "7 events in the vocabulary");
    let ids = host_ids(&task)?;
    let seq = ids.get(..HOST_SEQUENCE.len()).ok_or("ids")?;
    ensure!(task.wfa().sigma_max() == seq, "sigma_max in order");
    ensure!(task.wfa().params().progress() == HOST_PROGRESS, "p");
    ensure!(task.wfa().params().stationary() == HOST_STATIONARY, "c");
    for &e in &ids[..7] {
        ensure!(
            task.name(e).and_then(|n| task.event(n)) == Some(e),
            "name <-> id"
        );
    }
    // 5 advances and 3 deviations: 1.5^5 · 0.5^3.
    let ev = |i: usize| ids.get(i).copied().unwrap_or(EPS);
    let word = [ev(0), ev(5), ev(1), ev(2), ev(6), ev(3), ev(4), ev(4)];
    let f = task.wfa().score(&word).map_err(|_| "score")?;
    ensure!(f == 7.59375 * 0.125, "f = 1.5^5 · 0.5^3");
    let mut buf = [0u8; 160];
    let stored = task.store(&mut buf).map_err(|_| "store")?;
    ensure!(*stored == *inp.host, "re-encoding gives the host's bytes");
    Ok(())
}

fn host_all_words(inp: &Inputs<'_>) -> Outcome {
    let task = load(inp.host)?;
    let ids = host_ids(&task)?;
    let words = all_words::<8, 6, 7>(task.wfa(), &ids, 5)?;
    ensure!(words == word_count(8, 5), "walked every word");
    Ok(())
}

/// A copy of a task file in a fixed buffer, for editing without a heap.
struct Buf {
    bytes: [u8; 96],
    len: usize,
}

impl Buf {
    fn new(from: &[u8]) -> Self {
        let mut bytes = [0u8; 96];
        let len = from.len().min(bytes.len());
        if let (Some(dst), Some(src)) = (bytes.get_mut(..len), from.get(..len)) {
            dst.copy_from_slice(src);
        }
        Self { bytes, len }
    }

    fn set(mut self, at: usize, b: u8) -> Self {
        if let Some(x) = self.bytes.get_mut(at) {
            *x = b;
        }
        self
    }

    /// Replaces `range` with `with`.
    fn splice(mut self, start: usize, end: usize, with: &[u8]) -> Self {
        let mut out = [0u8; 96];
        let mut n = 0;
        let parts = [
            self.bytes.get(..start).unwrap_or(&[]),
            with,
            self.bytes.get(end..self.len).unwrap_or(&[]),
        ];
        for part in parts {
            for &b in part {
                if let Some(slot) = out.get_mut(n) {
                    *slot = b;
                    n += 1;
                }
            }
        }
        self.bytes = out;
        self.len = n;
        self
    }

    fn load(&self) -> Result<TaskFile<'_, 8, 8>, LoadError> {
        TaskFile::load(self.bytes.get(..self.len).unwrap_or(&[]))
    }
}

fn corrupted_each_error(inp: &Inputs<'_>) -> Outcome {
    use LoadError as E;
    let g = || Buf::new(inp.golden);
    ensure!(inp.golden.len() == 49, "golden file is 49 bytes");
    let cases: [(Buf, LoadError, &'static str); 20] = [
        (g().set(0, b'X'), E::BadMagic, "bad magic"),
        (g().splice(2, 49, &[]), E::Truncated, "2 bytes"),
        (g().splice(0, 49, b"PNG\x89"), E::BadMagic, "PNG"),
        (g().splice(0, 49, &[]), E::Truncated, "empty"),
        (
            g().set(4, 2),
            E::UnsupportedVersion { found: 2 },
            "version 2",
        ),
        (g().set(5, 7), E::UnsupportedKind { found: 7 }, "kind 7"),
        (g().splice(30, 49, &[]), E::Truncated, "cut at 30"),
        (g().splice(49, 49, &[0]), E::TrailingBytes, "trailing byte"),
        (g().set(7, 3), E::LengthMismatch, "header |sigma_max| = 3"),
        (g().set(6, 1), E::LengthMismatch, "header 1 name"),
        (g().set(6, 9), E::TooManyEvents { found: 9 }, "9 events > V"),
        (
            g().set(7, 9),
            E::SequenceTooLong { found: 9 },
            "|sigma_max| 9 > L",
        ),
        (
            g().set(14, 0xF0),
            E::Invalid(BuildError::Param(ParamError::Progress)),
            "p = 1.0",
        ),
        (
            g().splice(22, 24, &[0xF8, 0x3F]),
            E::Invalid(BuildError::Param(ParamError::Stationary)),
            "c = 1.5",
        ),
        (
            g().splice(14, 16, &[0xF8, 0x7F]),
            E::Invalid(BuildError::Param(ParamError::Progress)),
            "p = NaN",
        ),
        (
            g().set(48, 2),
            E::Invalid(BuildError::EventOutOfRange { position: 1 }),
            "id 2 not in the vocabulary",
        ),
        (
            g().splice(36, 46, b"\x0Apickup_box"),
            E::DuplicateName { event: 1 },
            "duplicate name",
        ),
        (g().set(26, 0xFF), E::Malformed, "invalid UTF-8"),
        (
            g().splice(36, 46, &[0]),
            E::EmptyName { event: 1 },
            "empty name",
        ),
        (
            g().splice(4, 5, &[0xFF, 0xFF, 0xFF, 0xFF]),
            E::Malformed,
            "overlong varint",
        ),
    ];
    for (buf, want, what) in &cases {
        ensure!(buf.load().err() == Some(*want), what);
    }
    ensure!(g().load().is_ok(), "the unedited copy loads");
    Ok(())
}

fn corrupted_never_panic(inp: &Inputs<'_>) -> Outcome {
    // Every prefix is refused; every single-byte change loads or is refused, never panics,
    // and whatever loads is a working task.
    for len in 0..inp.golden.len() {
        ensure!(
            TaskFile::<8, 8>::load(inp.golden.get(..len).ok_or("prefix")?).is_err(),
            "a strict prefix is refused"
        );
    }
    let mut loaded = 0u32;
    for at in 0..inp.golden.len() {
        for x in [0x01, 0x02, 0x10, 0x80, 0xFF] {
            let b = inp.golden.get(at).copied().unwrap_or(0) ^ x;
            let buf = Buf::new(inp.golden).set(at, b);
            if let Ok(task) = buf.load() {
                loaded += 1;
                let wfa = task.wfa();
                let f = wfa.score(wfa.sigma_max()).map_err(|_| "score")?;
                ensure!(
                    f == wfa.max_score(),
                    "a loaded task scores its sigma_max at p^n"
                );
            }
        }
    }
    // Flips inside the names and in low mantissa bits of p and c still decode.
    ensure!(loaded > 0, "some single-byte edits still load");
    Ok(())
}

fn step_errors(inp: &Inputs<'_>) -> Outcome {
    let task = load(inp.golden)?;
    let mut m = task.monitor();
    m.step(PICKUP_BOX).map_err(|_| "step")?;
    let before = m.clone();
    ensure!(
        m.step(Event::new(2)) == Err(StepError::UnknownEvent),
        "id 2 unknown"
    );
    ensure!(
        m.step(Event::new(65_533)) == Err(StepError::UnknownEvent),
        "id 65533 unknown"
    );
    ensure!(m == before, "a refused step changes nothing");
    let mut other = m.clone();
    ensure!(
        other.step(Event::OTHER).map(|s| s.kind) == Ok(StepKind::Deviated),
        "Event::OTHER is a deviation"
    );
    let bad = MonitorState {
        progress: 3,
        deviations: 0,
    };
    ensure!(
        m.set_state(bad) == Err(StepError::InvalidState),
        "progress 3 > n"
    );
    ensure!(m == before, "a refused set_state changes nothing");
    let sat = MonitorState {
        progress: 0,
        deviations: u64::MAX,
    };
    m.set_state(sat).map_err(|_| "set_state")?;
    m.step(OPEN_DOOR).map_err(|_| "step")?;
    ensure!(m.state().deviations == u64::MAX, "deviations saturate");
    ensure!(m.log_score().is_finite(), "log score stays finite");
    // A long off-task run: the linear score underflows, the log score keeps the sign.
    let mut m = task.monitor();
    for _ in 0..10_000 {
        ensure!(
            m.step(OPEN_DOOR).map(|s| s.kind) == Ok(StepKind::Deviated),
            "off-task"
        );
    }
    ensure!(
        m.score() == 0.0,
        "the linear score underflows, as documented"
    );
    let before = m.log_score();
    ensure!(
        m.step(PICKUP_BOX).map(|s| s.kind.score_change()) == Ok(ScoreChange::Rose),
        "progress still rises"
    );
    ensure!(m.log_score() > before, "log score rose");
    Ok(())
}

fn builder_rejections(_: &Inputs<'_>) -> Outcome {
    let p = Params::paper();
    ensure!(
        AcceptingWfa::<4>::new(&[], 2, p) == Err(BuildError::EmptySequence),
        "empty sequence"
    );
    ensure!(
        AcceptingWfa::<4>::new(&[PICKUP_BOX], 0, p) == Err(BuildError::NoEvents),
        "no events"
    );
    ensure!(
        AcceptingWfa::<4>::new(&[PICKUP_BOX], u16::MAX, p) == Err(BuildError::TooManyEvents),
        "too many events"
    );
    ensure!(
        AcceptingWfa::<1>::new(&[PICKUP_BOX, OPEN_DOOR], 2, p) == Err(BuildError::SequenceTooLong),
        "longer than L"
    );
    ensure!(
        AcceptingWfa::<4>::new(&[PICKUP_BOX, Event::new(2)], 2, p)
            == Err(BuildError::EventOutOfRange { position: 1 }),
        "id out of range"
    );
    ensure!(
        AcceptingWfa::<4>::new(&[EPS], 2, p) == Err(BuildError::EpsilonInSequence { position: 0 }),
        "eps in sigma_max"
    );
    let wfa = AcceptingWfa::<4>::new(&[PICKUP_BOX, OPEN_DOOR], 2, p).map_err(|_| "build")?;
    ensure!(
        DenseWfa::<f64, 2, 2>::from_accepting(&wfa) == Err(BuildError::TooManyStates),
        "dense: too many states"
    );
    ensure!(
        DenseWfa::<f64, 3, 1>::from_accepting(&wfa) == Err(BuildError::TooManyEvents),
        "dense: too many events"
    );
    for bad in [1.0, 0.5, f64::NAN, f64::INFINITY, -2.0] {
        ensure!(Params::new(bad, 0.75) == Err(ParamError::Progress), "bad p");
    }
    for bad in [0.0, 1.0, 1.5, -0.1, f64::NAN, f64::NEG_INFINITY] {
        ensure!(
            Params::new(1.25, bad) == Err(ParamError::Stationary),
            "bad c"
        );
    }
    ensure!(
        Params::new(1.25, 0.75) == Ok(Params::paper()),
        "paper params"
    );
    Ok(())
}

fn example2_steps(inp: &Inputs<'_>) -> Result<[tp2p_monitor::Step; 4], &'static str> {
    let task = load(inp.golden)?;
    let mut m = task.monitor();
    let mut steps = [tp2p_monitor::Step {
        kind: StepKind::Epsilon,
        from: 0,
        to: 0,
    }; 4];
    for (slot, e) in steps
        .iter_mut()
        .zip([PICKUP_BOX, PICKUP_BOX, EPS, OPEN_DOOR])
    {
        *slot = m.step(e).map_err(|_| "step")?;
    }
    Ok(steps)
}

fn shaper_paper(inp: &Inputs<'_>) -> Outcome {
    let shaper = RewardShaper::paper(1.0, 0.1).map_err(|_| "paper shaper")?;
    let steps = example2_steps(inp)?;
    // Def. 4.7 with R(s) = 0.5: +r_p, −r_c, 0, +r_p.
    let want = [1.0, -0.1, 0.0, 1.0];
    let mut total = 0.0;
    for (s, &w) in steps.iter().zip(&want) {
        let r = shaper.reward(0.5, s, 2, EpisodeEnd::Running);
        ensure!(r.env == 0.5 && r.shaping == w, "shaping term");
        ensure!(r.total() == 0.5 + w, "total = R(s) + shaping");
        let by_change = shaper.reward_for_change(0.5, s.kind.score_change());
        ensure!(by_change == Some(r), "reward_for_change agrees");
        total += r.shaping;
    }
    ensure!(close(total, 1.9), "sum of shaping terms = 1.9");
    Ok(())
}

/// Example 2's four steps end in a terminal state at the last one.
fn end_at(i: usize) -> EpisodeEnd {
    if i == 3 {
        EpisodeEnd::Terminated
    } else {
        EpisodeEnd::Running
    }
}

fn shaper_potential(inp: &Inputs<'_>) -> Outcome {
    let steps = example2_steps(inp)?;
    // Φ(k) = scale · k / n = k with scale 2, n 2; F = γ Φ(k') − Φ(k), Φ = 0 at a terminal step.
    let shaper = RewardShaper::potential(0.9, 2.0).map_err(|_| "potential shaper")?;
    let want = [0.9, -0.1, -0.1, -1.0];
    for (i, (s, &w)) in steps.iter().zip(&want).enumerate() {
        let r = shaper.reward(0.25, s, 2, end_at(i));
        ensure!(
            r.env == 0.25 && close(r.shaping, w),
            "F = gamma phi(k') - phi(k)"
        );
    }
    ensure!(
        shaper.reward_for_change(0.0, ScoreChange::Rose).is_none(),
        "potential needs progress, not a score change"
    );
    // γ = 1: the terms telescope to −Φ(k_0) = 0 over an episode ending in a terminal step.
    let shaper = RewardShaper::potential(1.0, 2.0).map_err(|_| "potential shaper")?;
    let sum: f64 = steps
        .iter()
        .enumerate()
        .map(|(i, s)| shaper.reward(0.0, s, 2, end_at(i)).shaping)
        .sum();
    ensure!(sum == 0.0, "undiscounted potential shaping telescopes to 0");
    Ok(())
}

fn shaper_rejections(_: &Inputs<'_>) -> Outcome {
    ensure!(
        RewardShaper::paper(-1.0, 0.0) == Err(ShapeError::Bonus),
        "r_p < 0"
    );
    ensure!(
        RewardShaper::paper(1.0, f64::NAN) == Err(ShapeError::Bonus),
        "r_c NaN"
    );
    ensure!(
        RewardShaper::potential(0.0, 1.0) == Err(ShapeError::Gamma),
        "gamma 0"
    );
    ensure!(
        RewardShaper::potential(1.1, 1.0) == Err(ShapeError::Gamma),
        "gamma > 1"
    );
    ensure!(
        RewardShaper::potential(f64::NAN, 1.0) == Err(ShapeError::Gamma),
        "gamma NaN"
    );
    ensure!(
        RewardShaper::potential(0.9, f64::INFINITY) == Err(ShapeError::Scale),
        "scale inf"
    );
    Ok(())
}

fn edge_triggers(_: &Inputs<'_>) -> Outcome {
    let key = Event::new(3);
    let door = Event::new(4);
    let levels = [key, key, key, EPS, EPS, door, door, key];
    let want = [key, EPS, EPS, EPS, EPS, door, EPS, key];
    let mut edge = EdgeTrigger::new();
    for (&l, &w) in levels.iter().zip(&want) {
        ensure!(edge.filter(l) == w, "EdgeTrigger turns repeats into eps");
    }
    let mut edges = RisingEdges::new();
    let mut got = [EPS; 2];
    ensure!(edges.update(0b101, &mut got) == 2, "two rising edges");
    ensure!(got == [Event::new(0), Event::new(2)], "in id order");
    ensure!(
        edges.update(0b111, &mut got) == 1 && got[0] == Event::new(1),
        "one new"
    );
    ensure!(edges.update(0b111, &mut got) == 0, "none new");
    Ok(())
}
