//! `tp2p monitor`, `tp2p emit`, `tp2p watch`: the task monitor as a process, over
//! [`tp2p_ipc`] (iceoryx2). The contract (service names, payloads, flags) is `docs/ipc.md`;
//! the daemon's per-event logic and its restart marker are [`tp2p_ipc::daemon`]. Here are the
//! flags, the transport loop, signals and messages.

// Doc comments on the clap types are the `--help` text, where backticks would show literally.
#![allow(clippy::doc_markdown)]

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::{Args, ValueEnum};
use serde::Serialize;
use tp2p_ipc::daemon::{Daemon, Marker, Outcome};
use tp2p_ipc::{Event, Node, Progress, Publisher, Subscriber, Task, ThreadSafe, Wait};
use tp2p_monitor::RewardShaper;
use tp2p_task::{Compiled, HOST_CAPACITY, read_task};

#[cfg(feature = "zenoh")]
use crate::bridge_cmd::Served;
use crate::commands::line as say;
use crate::exit::{Output, Usage};
#[cfg(not(feature = "zenoh"))]
use no_zenoh::Served;

/// A build without Zenoh serves nothing there (the calls `tp2p monitor` makes of
/// `bridge_cmd::Served`).
#[cfg(not(feature = "zenoh"))]
mod no_zenoh {
    pub(crate) struct Served;

    // The signatures of the Zenoh build's `Served`.
    #[allow(clippy::unused_self, clippy::unnecessary_wraps)]
    impl Served {
        pub(crate) fn describe(&self) -> String {
            String::new()
        }

        pub(crate) fn failed(&self) -> bool {
            false
        }

        pub(crate) fn event(&self, _: &tp2p_ipc::Event) -> anyhow::Result<()> {
            Ok(())
        }

        pub(crate) fn close(
            self,
            _: &std::sync::Mutex<super::Core>,
        ) -> anyhow::Result<Option<u64>> {
            Ok(None)
        }
    }
}

/// How often an idle daemon checks for SIGINT/SIGTERM and hands history to new subscribers.
const TICK: Duration = Duration::from_millis(50);
/// Individual reports of lost events and unknown ids before they are only counted.
const REPORT_LIMIT: u64 = 10;

/// Reward shaping of the daemon's `reward` field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ShapingMode {
    /// Def. 4.7: +r_p when the score rose, −r_c when it fell.
    Paper,
    /// γΦ(k') − Φ(k) with Φ(k) = scale·k/n (policy-invariant).
    Potential,
}

/// `tp2p monitor --wfa TASK.wfa`.
#[derive(Debug, Clone, Args)]
pub struct MonitorArgs {
    /// Task file.
    #[arg(long, value_name = "TASK.wfa")]
    pub wfa: PathBuf,
    /// Task name: the services are tp2p/NAME/events and tp2p/NAME/progress.
    #[arg(long, value_name = "NAME", default_value = tp2p_ipc::DEFAULT_TASK)]
    pub task: String,
    /// Reward shaping of the progress' reward field.
    #[arg(long, value_enum, default_value_t = ShapingMode::Paper)]
    pub shaping: ShapingMode,
    /// Progress bonus r_p (paper shaping).
    #[arg(long, value_name = "R", default_value_t = 1.0)]
    pub r_p: f64,
    /// Off-task penalty r_c (paper shaping).
    #[arg(long, value_name = "R", default_value_t = 1.0)]
    pub r_c: f64,
    /// Discount γ (potential shaping); must match the learner's.
    #[arg(long, value_name = "G", default_value_t = 0.99)]
    pub gamma: f64,
    /// Φ at completion (potential shaping).
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub scale: f64,
    /// How to wait for events: adaptive (spin 10 µs, then sleep on the event service),
    /// blocking (sleep at once) or busy-poll (spin: lowest latency, one core at 100 %).
    #[arg(long, value_enum, value_name = "MODE", default_value_t = Wait::Adaptive)]
    pub wait: Wait,
    /// Same as --wait busy-poll.
    #[arg(long, conflicts_with = "wait")]
    pub busy_poll: bool,
    /// What an event id outside the task's vocabulary is: off-task (stepped as a deviation and
    /// published), ignore or error (counted and reported, not published).
    #[arg(long, value_enum, value_name = "RULE", default_value_t = tp2p_monitor::UnknownEvent::OffTask)]
    pub unknown: tp2p_monitor::UnknownEvent,
    /// Also serve the task on Zenoh from this process, as `tp2p bridge` would (and instead of
    /// it): progress and local events published there, events from other hosts stepped inside
    /// Zenoh's receive callback, one hop fewer each way.
    #[cfg(feature = "zenoh")]
    #[command(flatten)]
    pub zenoh: crate::bridge_cmd::ZenohEndpoints,
}

/// `tp2p emit --wfa TASK.wfa EVENT...`.
#[derive(Debug, Clone, Args)]
pub struct EmitArgs {
    /// Task file (its vocabulary maps names to ids).
    #[arg(long, value_name = "TASK.wfa")]
    pub wfa: PathBuf,
    /// Task name.
    #[arg(long, value_name = "NAME", default_value = tp2p_ipc::DEFAULT_TASK)]
    pub task: String,
    /// Pause between events, in milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 0)]
    pub interval_ms: u64,
    /// How long to wait for the monitor's progress on the last event, in milliseconds; emit
    /// exits early when it arrives (0: do not wait; events sent just before exit may then be
    /// lost if the monitor has not read them yet).
    #[arg(long, value_name = "MS", default_value_t = 2000)]
    pub wait_ms: u64,
    /// Event names, in order. All are checked before the first is sent.
    #[arg(value_name = "EVENT", required = true)]
    pub events: Vec<String>,
}

/// `tp2p watch`.
#[derive(Debug, Clone, Args)]
pub struct WatchArgs {
    /// Task name.
    #[arg(long, value_name = "NAME", default_value = tp2p_ipc::DEFAULT_TASK)]
    pub task: String,
    /// Task file, to show event names instead of ids.
    #[arg(long, value_name = "TASK.wfa")]
    pub wfa: Option<PathBuf>,
    /// One JSON object per progress on stdout.
    #[arg(long)]
    pub json: bool,
    /// Exit after this many progress samples.
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
}

/// Set by SIGINT/SIGTERM/SIGHUP; every loop here checks it at least once per [`TICK`].
static STOP: AtomicBool = AtomicBool::new(false);

fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Installs the handler once per process (tests call the commands more than once).
fn handle_signals() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Without a handler the default action still ends the process; only the summary and
        // the clean-exit marker would be lost.
        let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
    });
}

/// The stop flag, set by SIGINT/SIGTERM/SIGHUP (for `tp2p bridge`, which runs the same way).
#[cfg(feature = "zenoh")]
pub(crate) fn stop_flag() -> &'static AtomicBool {
    handle_signals();
    &STOP
}

/// Validates the task name; starts iceoryx2's logging and the signal handler.
pub(crate) fn task_name(name: &str) -> anyhow::Result<Task> {
    tp2p_ipc::init_logging();
    handle_signals();
    Ok(Task::new(name)?)
}

fn shaper(args: &MonitorArgs) -> anyhow::Result<RewardShaper> {
    match args.shaping {
        ShapingMode::Paper => RewardShaper::paper(args.r_p, args.r_c),
        ShapingMode::Potential => RewardShaper::potential(args.gamma, args.scale),
    }
    .context("invalid reward shaping")
}

/// What the daemon found worth a warning. The main loop prints them: the step may have run in
/// Zenoh's receive callback, which has no terminal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Warning {
    Lost {
        lost: u64,
        seq: u64,
        publisher: u128,
    },
    Unknown {
        id: u16,
        seq: u64,
        last: bool,
    },
}

/// The daemon and its outputs behind one lock. The iceoryx2 loop and (with Zenoh) Zenoh's
/// receive callback both step it; stepping and publishing under the lock keeps the progress
/// in one order on every transport.
pub(crate) struct Core {
    daemon: Daemon<HOST_CAPACITY>,
    progress: Publisher<Progress, ThreadSafe>,
    warnings: Vec<Warning>,
    #[cfg(feature = "zenoh")]
    pub(crate) zenoh: Option<crate::bridge_cmd::Outbound>,
}

impl Core {
    /// Steps on `event` from `publisher` and publishes the progress (Zenoh's callback; the
    /// iceoryx2 loop reports the warnings in between).
    #[cfg(feature = "zenoh")]
    pub(crate) fn step(&mut self, event: &Event, publisher: u128) -> anyhow::Result<()> {
        let outcome = self.handle(event, publisher);
        self.publish(outcome)
    }

    /// Steps on `event`; what to publish. Its warnings are queued.
    fn handle(&mut self, event: &Event, publisher: u128) -> Outcome {
        let before = self.daemon.stats;
        let (lost, outcome) = self.daemon.handle(event, publisher);
        if lost > 0 && before.gaps < REPORT_LIMIT {
            let seq = event.seq;
            self.warnings.push(Warning::Lost {
                lost,
                seq,
                publisher,
            });
        }
        if outcome == Outcome::Unknown && before.unknown < REPORT_LIMIT {
            let last = before.unknown + 1 == REPORT_LIMIT;
            let (id, seq) = (event.event, event.seq);
            self.warnings.push(Warning::Unknown { id, seq, last });
        }
        outcome
    }

    /// Publishes a progress on iceoryx2 and, when served, on Zenoh.
    fn publish(&self, outcome: Outcome) -> anyhow::Result<()> {
        if let Outcome::Progress(p) = outcome {
            self.progress.send(p)?;
            #[cfg(feature = "zenoh")]
            if let Some(z) = &self.zenoh {
                z.progress(&p)?;
            }
        }
        Ok(())
    }
}

pub(crate) fn lock(core: &Mutex<Core>) -> anyhow::Result<MutexGuard<'_, Core>> {
    core.lock()
        .map_err(|_| anyhow::anyhow!("a thread of the monitor panicked"))
}

/// `tp2p monitor`: runs until SIGINT or SIGTERM, then prints its counts on stderr.
///
/// # Errors
/// Bad task file or name (exit 2); iceoryx2 or Zenoh failures, a second daemon (or bridge,
/// with Zenoh) for the task (exit 1).
pub(crate) fn monitor(args: &MonitorArgs, err: &mut dyn Write) -> anyhow::Result<()> {
    let loaded = read_task(&args.wfa)?;
    let task = task_name(&args.task)?;
    let shaper = shaper(args)?;
    // Thread-safe ports: Zenoh's callback publishes too (the same shared memory as
    // single-threaded ports; only a mutex more per operation).
    let node = Node::thread_safe(&format!("tp2p-monitor-{task}"), None)?;
    let root = PathBuf::from(node.config().global.root_path().to_string());
    let (marker, crashed) = Marker::acquire(&root, &task)?;
    let daemon = Daemon::new(loaded.task.monitor(), shaper, crashed).with_unknown(args.unknown);
    // A start that fails (a port in use, a bridge running) serves nothing: the next monitor
    // must not read it as a crash.
    let (marker, (events, core, served)) =
        marker.start(crashed, || set_up(args, &node, &task, &root, daemon))?;
    say(err, &started(args, &loaded.task, &task, crashed, &served))?;
    let result = run_daemon(&events, &core, &served, &loaded.task, err);
    let closed = served.close(&core);
    let s = lock(&core)?.daemon.stats;
    // Report even after a failure, then release the marker only on a clean stop.
    say(
        err,
        &format!(
            "tp2p monitor: stopped: {} events, {} progress published, {} lost in {} gaps, {} unknown ids{}{}",
            s.events,
            s.published,
            s.lost,
            s.gaps,
            s.unknown,
            match &closed {
                Ok(Some(n)) => format!(", {n} malformed events from Zenoh dropped"),
                _ => String::new(),
            },
            if s.restarted { ", restarted" } else { "" }
        ),
    )?;
    result?;
    closed?;
    Ok(marker.release()?)
}

/// The monitor's events subscriber, its core and its Zenoh side.
type MonitorParts = (
    Subscriber<Event, ThreadSafe>,
    std::sync::Arc<Mutex<Core>>,
    Served,
);

/// The monitor's ports, its core and (with endpoints) its Zenoh side.
fn set_up(
    args: &MonitorArgs,
    node: &Node<ThreadSafe>,
    task: &Task,
    root: &std::path::Path,
    daemon: Daemon<HOST_CAPACITY>,
) -> anyhow::Result<MonitorParts> {
    let wait = if args.busy_poll {
        Wait::BusyPoll
    } else {
        args.wait
    };
    let events = node.event_subscriber(task, wait)?;
    let core = std::sync::Arc::new(Mutex::new(Core {
        daemon,
        progress: node.progress_publisher(task)?,
        warnings: Vec::new(),
        #[cfg(feature = "zenoh")]
        zenoh: None,
    }));
    #[cfg(feature = "zenoh")]
    let served = Served::start(&args.zenoh, task, root, &core)?;
    #[cfg(not(feature = "zenoh"))]
    let served = {
        let _ = root;
        Served
    };
    Ok((events, core, served))
}

/// The start-up line.
fn started(
    args: &MonitorArgs,
    compiled: &Compiled,
    task: &Task,
    crashed: bool,
    served: &Served,
) -> String {
    format!(
        "tp2p monitor: task {task} from {}: sigma_max {} ({} events), vocabulary of {}; \
         {} -> {}{}{}",
        args.wfa.display(),
        compiled.sigma_max_names().join(" "),
        compiled.len(),
        compiled.vocabulary().len(),
        task.events_service(),
        task.progress_service(),
        served.describe(),
        if crashed {
            "; the previous monitor of this task died: progress is flagged restarted"
        } else {
            ""
        }
    )
}

fn run_daemon(
    events: &Subscriber<Event, ThreadSafe>,
    core: &Mutex<Core>,
    served: &Served,
    task: &Compiled,
    err: &mut dyn Write,
) -> anyhow::Result<()> {
    let mut last_tick = Instant::now();
    loop {
        if last_tick.elapsed() >= TICK {
            if stop_requested() || served.failed() {
                return Ok(());
            }
            // Hands the latest progress (history) to subscribers that joined while idle.
            let mut c = lock(core)?;
            c.progress.update_connections()?;
            report(&mut c.warnings, task, err)?;
            drop(c);
            last_tick = Instant::now();
        }
        let Some(r) = events.recv_timeout(TICK)? else {
            continue;
        };
        let mut c = lock(core)?;
        let outcome = c.handle(&r.value, r.publisher);
        // Said before the progress goes out, so a reader of both sees the warning first.
        report(&mut c.warnings, task, err)?;
        c.publish(outcome)?;
        drop(c);
        served.event(&r.value)?;
    }
}

/// Prints and forgets the warnings.
fn report(warnings: &mut Vec<Warning>, task: &Compiled, err: &mut dyn Write) -> anyhow::Result<()> {
    for w in warnings.drain(..) {
        match w {
            Warning::Lost { lost, seq, publisher } => writeln!(
                err,
                "tp2p monitor: warning: {lost} event(s) lost before seq {seq} of publisher {publisher:032x}"
            ),
            Warning::Unknown { id, seq, last } => writeln!(
                err,
                "tp2p monitor: warning: event id {id} (seq {seq}) is not in the vocabulary of {} events; ignored{}",
                task.vocabulary().len(),
                if last {
                    " (further unknown ids are only counted)"
                } else {
                    ""
                }
            ),
        }
        .map_err(Output)?;
    }
    Ok(())
}

/// Maps `names` through the task's one naming rule ([`Compiled::resolve`]); ε, which that rule
/// allows, is no event to send.
fn resolve(task: &Compiled, names: &[String]) -> anyhow::Result<Vec<u16>> {
    // An emitter refuses a name its task does not know (a typo would otherwise pass silently);
    // the daemon applies its own `--unknown` rule to the ids it receives.
    let events = task.resolve(names, tp2p_monitor::UnknownEvent::Error)?;
    if let Some(i) = events.iter().position(|e| e.is_epsilon()) {
        return Err(Usage(format!(
            "event {} ({:?}) is the empty event ε, which is not sent; the task's events are: {}",
            i + 1,
            names.get(i).map_or("", String::as_str),
            task.vocabulary().join(", ")
        ))
        .into());
    }
    Ok(events.iter().map(|e| e.id()).collect())
}

/// `tp2p emit`: checks every name, then sends the events in order.
///
/// # Errors
/// Bad task file, unknown event names (exit 2, nothing sent); iceoryx2 failures.
pub(crate) fn emit(
    args: &EmitArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> anyhow::Result<()> {
    let loaded = read_task(&args.wfa)?;
    let task = task_name(&args.task)?;
    let ids = resolve(&loaded.task, &args.events)?;
    let node = Node::new(&format!("tp2p-emit-{task}"))?;
    let mut publisher = node.event_publisher(&task)?;
    let progress = node.progress_subscriber(&task, Wait::Blocking)?;
    // Skip the history (an earlier event's progress).
    while progress.try_recv()?.is_some() {}
    let monitor_up = publisher.subscribers() > 0;
    if !monitor_up {
        writeln!(
            err,
            "tp2p emit: warning: no monitor is subscribed to {}; these events reach nobody",
            task.events_service()
        )
        .map_err(Output)?;
    }
    for (i, (name, &id)) in args.events.iter().zip(&ids).enumerate() {
        if i > 0 && args.interval_ms > 0 {
            std::thread::sleep(Duration::from_millis(args.interval_ms));
        }
        if stop_requested() {
            break;
        }
        let e = publisher.emit(id)?;
        writeln!(out, "sent seq {} {name} (id {id})", e.seq).map_err(Output)?;
    }
    // Samples of a publisher that exits before the monitor read them can be lost (seen in
    // tests), so wait until the monitor has stepped on the last event (its progress carries
    // that event_seq) before exiting.
    let last = publisher.peek_seq().checked_sub(1);
    if let (true, Some(last)) = (monitor_up && args.wait_ms > 0, last) {
        let end = Instant::now() + Duration::from_millis(args.wait_ms);
        let mut confirmed = false;
        while !confirmed && !stop_requested() {
            let now = Instant::now();
            if now >= end {
                break;
            }
            let left = (end - now).min(TICK);
            if let Some(r) = progress.recv_timeout(left)? {
                confirmed = r.value.event_seq == last;
            }
        }
        if !confirmed {
            writeln!(
                err,
                "tp2p emit: warning: no progress for seq {last} within {} ms",
                args.wait_ms
            )
            .map_err(Output)?;
        }
    }
    out.flush().map_err(Output)?;
    Ok(())
}

/// One progress sample as `watch --json` prints it (the flag bits spelled out as booleans).
#[derive(Debug, Clone, Serialize)]
#[allow(clippy::struct_excessive_bools)]
pub struct ProgressLine {
    /// Progress seq.
    pub seq: u64,
    /// Seq of the causing event.
    pub event_seq: u64,
    /// Stamp of the causing event.
    pub stamp_ns: u64,
    /// Vocabulary id.
    pub event: u16,
    /// Its name (with --wfa).
    pub event_name: Option<String>,
    /// The next event of sigma_max (with --wfa; none when done).
    pub next: Option<String>,
    /// k.
    pub progress: u16,
    /// n.
    pub length: u16,
    /// f(w).
    pub score: f64,
    /// ln f(w).
    pub log_score: f64,
    /// Shaping term.
    pub reward: f64,
    /// Raw flags.
    pub flags: u16,
    /// Bit 0.
    pub done: bool,
    /// Bit 1.
    pub deviated: bool,
    /// Bit 2.
    pub gap: bool,
    /// Bit 3.
    pub restarted: bool,
    /// Progress samples this watcher missed just before this one (it was too slow, or it
    /// joined late).
    pub missed: u64,
}

fn line(p: &Progress, task: Option<&Compiled>, missed: u64) -> ProgressLine {
    let name = |id: u16| task.and_then(|t| t.name(tp2p_monitor::Event::new(id)).map(str::to_owned));
    let next = task.and_then(|t| {
        t.sigma_max()
            .get(usize::from(p.progress))
            .and_then(|&e| t.name(e).map(str::to_owned))
    });
    ProgressLine {
        seq: p.seq,
        event_seq: p.event_seq,
        stamp_ns: p.stamp_ns,
        event: p.event,
        event_name: name(p.event),
        next,
        progress: p.progress,
        length: p.length,
        score: p.score(),
        log_score: p.log_score,
        reward: p.reward,
        flags: p.flags,
        done: p.is_done(),
        deviated: p.deviated(),
        gap: p.after_gap(),
        restarted: p.restarted(),
        missed,
    }
}

fn bar(k: u16, n: u16) -> String {
    const WIDTH: usize = 20;
    let filled = if n == 0 {
        WIDTH
    } else {
        usize::from(k.min(n)) * WIDTH / usize::from(n)
    };
    format!("[{}{}]", "#".repeat(filled), ".".repeat(WIDTH - filled))
}

fn human(l: &ProgressLine) -> String {
    let ev = l
        .event_name
        .clone()
        .unwrap_or_else(|| format!("#{}", l.event));
    let stage = if l.done {
        "done".to_owned()
    } else {
        l.next
            .as_ref()
            .map_or_else(|| "next ?".to_owned(), |n| format!("next {n}"))
    };
    let mut notes = Vec::new();
    if l.deviated {
        notes.push("off-task".to_owned());
    }
    if l.gap {
        notes.push("events lost".to_owned());
    }
    if l.restarted {
        notes.push("monitor restarted".to_owned());
    }
    if l.missed > 0 {
        notes.push(format!("missed {} progress", l.missed));
    }
    format!(
        "{} {}/{}  {ev} -> {stage}  score {:.6} (log {:.6})  reward {:+.3}  seq {}{}",
        bar(l.progress, l.length),
        l.progress,
        l.length,
        l.score,
        l.log_score,
        l.reward,
        l.seq,
        if notes.is_empty() {
            String::new()
        } else {
            format!("  [{}]", notes.join(", "))
        }
    )
}

/// `tp2p watch`: prints progress until SIGINT/SIGTERM (or `--count` samples). On a terminal
/// the line is redrawn in place; otherwise one line per sample.
///
/// # Errors
/// Bad task file or name (exit 2); iceoryx2 failures; output errors.
pub(crate) fn watch(
    args: &WatchArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> anyhow::Result<()> {
    let loaded = args.wfa.as_deref().map(read_task).transpose()?;
    let task_file = loaded.as_ref().map(|l| &l.task);
    let task = task_name(&args.task)?;
    let node = Node::new(&format!("tp2p-watch-{task}"))?;
    let sub = node.progress_subscriber(&task, Wait::Blocking)?;
    let tty = !args.json && std::io::stdout().is_terminal();
    writeln!(
        err,
        "tp2p watch: waiting for progress on {}",
        task.progress_service()
    )
    .map_err(Output)?;
    let mut last: Option<(u128, u64)> = None;
    let mut seen = 0u64;
    while args.count.is_none_or(|c| seen < c) {
        if stop_requested() {
            break;
        }
        let Some(r) = sub.recv_timeout(TICK * 4)? else {
            continue;
        };
        let p = r.value;
        let missed = match last {
            Some((publisher, seq)) if publisher == r.publisher => p.seq.saturating_sub(seq + 1),
            Some(_) => {
                writeln!(err, "tp2p watch: a new monitor instance is publishing")
                    .map_err(Output)?;
                0
            }
            None => 0,
        };
        last = Some((r.publisher, p.seq));
        seen += 1;
        let l = line(&p, task_file, missed);
        if args.json {
            let s = serde_json::to_string(&l).context("cannot produce JSON output")?;
            writeln!(out, "{s}").map_err(Output)?;
        } else if tty {
            write!(out, "\r\x1b[2K{}", human(&l)).map_err(Output)?;
        } else {
            writeln!(out, "{}", human(&l)).map_err(Output)?;
        }
        out.flush().map_err(Output)?;
    }
    if tty {
        writeln!(out).map_err(Output)?;
    }
    Ok(())
}
