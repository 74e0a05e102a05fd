//! `tp2p monitor`, `tp2p emit`, `tp2p watch`: the task monitor as a process, over
//! [`tp2p_ipc`] (iceoryx2). The contract (service names, payloads, flags) is `docs/ipc.md`.
//!
//! The daemon steps the accepting monitor of Def. 4.3 ([`tp2p_monitor::Monitor`]) on every
//! event of `tp2p/<task>/events` and publishes its progress, `ln f(w)` and the shaping term of
//! Def. 4.7 (or the potential-based rule) on `tp2p/<task>/progress`.
//!
//! Restarts: the daemon holds an exclusive lock on `<root-path>/tp2p-<task>.monitor` (the
//! iceoryx2 config's `root-path`) and writes its pid there; a clean exit empties the file. A
//! daemon that finds the file non-empty knows its predecessor died without shutting down and
//! sets [`flags::RESTARTED`] on all its progress. The lock also refuses a second daemon for
//! the same task.

// Doc comments on the clap types are the `--help` text, where backticks would show literally.
#![allow(clippy::doc_markdown)]

use std::collections::HashMap;
use std::fs::{File, TryLockError};
use std::io::{IsTerminal, Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use serde::Serialize;
use tp2p_ipc::{Event, IpcError, Node, Progress, Publisher, Task, Wait, flags};
use tp2p_monitor::{RewardShaper, StepKind};

use crate::error::{Exit, HostError};
use crate::export::{self, Compiled};

/// How often an idle daemon checks for SIGINT/SIGTERM and hands history to new subscribers.
const TICK: Duration = Duration::from_millis(50);
/// Individual reports of lost events and unknown ids before they are only counted.
const REPORT_LIMIT: u64 = 10;

/// Errors of the IPC subcommands.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IpcCmdError {
    /// The transport failed (or the task name is invalid).
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// An event name given to `emit` is not in the task's vocabulary.
    #[error("unknown event {name:?} (event {position}); the task's events are: {known}")]
    UnknownEvent {
        /// The name given.
        name: String,
        /// 1-based position among the names given.
        position: usize,
        /// The vocabulary, comma-separated.
        known: String,
    },
    /// Another `tp2p monitor` runs for this task.
    #[error("another tp2p monitor (pid {pid}) is running for task {task:?} (lock {})", path.display())]
    AlreadyRunning {
        /// The task.
        task: String,
        /// What the lock file says.
        pid: String,
        /// The lock file.
        path: PathBuf,
    },
    /// The restart marker could not be used.
    #[error("cannot use the monitor lock file {}", path.display())]
    Lock {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

impl IpcCmdError {
    /// Exit code: bad names are the input's fault, the rest is a runtime failure.
    pub fn exit(&self) -> Exit {
        match self {
            Self::Ipc(IpcError::InvalidTask { .. }) | Self::UnknownEvent { .. } => Exit::BadInput,
            _ => Exit::Failure,
        }
    }
}

fn ipc(e: IpcError) -> HostError {
    HostError::Ipc(IpcCmdError::Ipc(e))
}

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
    /// Spin on the events queue instead of sleeping on the event service (lowest latency,
    /// one core at 100 %).
    #[arg(long)]
    pub busy_poll: bool,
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

/// What the daemon counted; printed on stderr when it stops.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct MonitorStats {
    /// Events received.
    pub events: u64,
    /// Progress samples published.
    pub published: u64,
    /// Gaps in event seq (each one or more lost events).
    pub gaps: u64,
    /// Events lost in those gaps.
    pub lost: u64,
    /// Events whose id is outside the vocabulary (or ε): counted, not stepped.
    pub unknown: u64,
    /// Whether this instance found a crashed predecessor.
    pub restarted: bool,
}

/// The lock and restart marker of one task's daemon.
struct Marker {
    file: File,
    path: PathBuf,
}

impl Marker {
    /// Locks the marker; `Ok((marker, previous instance crashed))`.
    fn acquire(dir: &Path, task: &Task) -> Result<(Self, bool), IpcCmdError> {
        let path = dir.join(format!("tp2p-{task}.monitor"));
        let lock_err = |source| IpcCmdError::Lock {
            path: path.clone(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(lock_err)?;
        let mut file = File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(lock_err)?;
        let mut before = String::new();
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let _ = file.read_to_string(&mut before);
                return Err(IpcCmdError::AlreadyRunning {
                    task: task.to_string(),
                    pid: before.trim().to_owned(),
                    path,
                });
            }
            Err(TryLockError::Error(e)) => return Err(lock_err(e)),
        }
        file.read_to_string(&mut before).map_err(lock_err)?;
        let crashed = !before.trim().is_empty();
        file.set_len(0).map_err(lock_err)?;
        file.rewind().map_err(lock_err)?;
        writeln!(file, "{}", std::process::id()).map_err(lock_err)?;
        file.sync_all().map_err(lock_err)?;
        Ok((Self { file, path }, crashed))
    }

    /// A clean exit: empty the marker (the lock goes with the file handle).
    fn release(self) -> Result<(), IpcCmdError> {
        self.file.set_len(0).map_err(|source| IpcCmdError::Lock {
            path: self.path.clone(),
            source,
        })
    }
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

fn task_name(name: &str) -> Result<Task, HostError> {
    tp2p_ipc::init_logging();
    handle_signals();
    Task::new(name).map_err(ipc)
}

fn shaper(args: &MonitorArgs) -> Result<RewardShaper, HostError> {
    match args.shaping {
        ShapingMode::Paper => RewardShaper::paper(args.r_p, args.r_c),
        ShapingMode::Potential => RewardShaper::potential(args.gamma, args.scale),
    }
    .map_err(HostError::Shape)
}

/// The daemon's per-event logic, separate from the transport so it can be tested directly.
pub struct Daemon {
    monitor: tp2p_monitor::Monitor<{ export::HOST_CAPACITY }>,
    shaper: RewardShaper,
    next_seq: HashMap<u128, u64>,
    gap_pending: bool,
    restarted: bool,
    progress_seq: u64,
    /// What happened so far.
    pub stats: MonitorStats,
}

/// What [`Daemon::handle`] made of one event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Publish this progress.
    Progress(Progress),
    /// The id is outside the vocabulary: counted, nothing published.
    Unknown,
}

impl Daemon {
    /// A daemon for `task` at progress 0.
    pub fn new(task: &Compiled, shaper: RewardShaper, restarted: bool) -> Self {
        Self {
            monitor: task.wfa().monitor(),
            shaper,
            next_seq: HashMap::new(),
            gap_pending: false,
            restarted,
            progress_seq: 0,
            stats: MonitorStats {
                restarted,
                ..MonitorStats::default()
            },
        }
    }

    /// Steps the monitor on `event` from `publisher`. Returns the lost-event count of a gap
    /// in that publisher's seq (0 if none) and the outcome.
    pub fn handle(&mut self, event: &Event, publisher: u128) -> (u64, Outcome) {
        self.stats.events += 1;
        // A publisher first seen mid-stream lost its first events to us too.
        let expected = self.next_seq.get(&publisher).copied().unwrap_or(0);
        let lost = event.seq.saturating_sub(expected);
        if lost > 0 {
            self.stats.gaps += 1;
            self.stats.lost += lost;
            self.gap_pending = true;
        }
        self.next_seq.insert(publisher, event.seq.saturating_add(1));
        let e = tp2p_monitor::Event::new(event.event);
        // Ids past the vocabulary (and ε, which is never sent) are not steps of this task.
        // The monitor refuses ids past the vocabulary itself; ε it would accept as a no-op.
        let Some(step) = self
            .monitor
            .step(e)
            .ok()
            .filter(|s| s.kind != StepKind::Epsilon)
        else {
            self.stats.unknown += 1;
            return (lost, Outcome::Unknown);
        };
        let n = self.monitor.len();
        let reward = self.shaper.reward(0.0, &step, n, false).shaping;
        let mut f = 0;
        if self.monitor.is_done() {
            f |= flags::DONE;
        }
        if step.kind == StepKind::Deviated {
            f |= flags::DEVIATED;
        }
        if self.gap_pending {
            f |= flags::GAP;
        }
        if self.restarted {
            f |= flags::RESTARTED;
        }
        self.gap_pending = false;
        let p = Progress {
            seq: self.progress_seq,
            event_seq: event.seq,
            stamp_ns: event.stamp_ns,
            log_score: self.monitor.log_score(),
            reward,
            event: event.event,
            progress: self.monitor.progress(),
            length: n,
            flags: f,
        };
        self.progress_seq += 1;
        self.stats.published += 1;
        (lost, Outcome::Progress(p))
    }
}

/// `tp2p monitor`: runs until SIGINT or SIGTERM, then prints its counts on stderr.
///
/// # Errors
/// Bad task file or name (exit 2); iceoryx2 failures, a second daemon for the task (exit 1).
pub fn monitor_cmd(args: &MonitorArgs, err: &mut dyn Write) -> Result<(), HostError> {
    let loaded = export::read_task(&args.wfa)?;
    let task = task_name(&args.task)?;
    let shaper = shaper(args)?;
    let node = Node::new(&format!("tp2p-monitor-{task}")).map_err(ipc)?;
    let root = PathBuf::from(node.config().global.root_path().to_string());
    let (marker, crashed) = Marker::acquire(&root, &task).map_err(HostError::Ipc)?;
    let wait = if args.busy_poll {
        Wait::BusyPoll
    } else {
        Wait::Blocking
    };
    let events = node.event_subscriber(&task, wait).map_err(ipc)?;
    let mut progress = node.progress_publisher(&task).map_err(ipc)?;
    let mut daemon = Daemon::new(&loaded.task, shaper, crashed);
    let out = |err: &mut dyn Write, s: &str| writeln!(err, "{s}").map_err(HostError::Output);
    out(
        err,
        &format!(
            "tp2p monitor: task {task} from {}: sigma_max {} ({} events), vocabulary of {}; \
             {} -> {}{}",
            args.wfa.display(),
            loaded.task.sigma_max_names().join(" "),
            loaded.task.len(),
            loaded.task.vocabulary().len(),
            task.events_service(),
            task.progress_service(),
            if crashed {
                "; the previous monitor of this task died: progress is flagged restarted"
            } else {
                ""
            }
        ),
    )?;
    let result = run_daemon(&events, &mut progress, &mut daemon, &loaded.task, err);
    let s = daemon.stats;
    // Report even after a failure, then release the marker only on a clean stop.
    out(
        err,
        &format!(
            "tp2p monitor: stopped: {} events, {} progress published, {} lost in {} gaps, {} unknown ids{}",
            s.events,
            s.published,
            s.lost,
            s.gaps,
            s.unknown,
            if s.restarted { ", restarted" } else { "" }
        ),
    )?;
    result?;
    marker.release().map_err(HostError::Ipc)
}

fn run_daemon(
    events: &tp2p_ipc::Subscriber<Event>,
    progress: &mut Publisher<Progress>,
    daemon: &mut Daemon,
    task: &Compiled,
    err: &mut dyn Write,
) -> Result<(), HostError> {
    let mut last_tick = Instant::now();
    loop {
        if last_tick.elapsed() >= TICK {
            if stop_requested() {
                return Ok(());
            }
            // Hands the latest progress (history) to subscribers that joined while idle.
            progress.update_connections().map_err(ipc)?;
            last_tick = Instant::now();
        }
        let Some(r) = events.recv_timeout(TICK).map_err(ipc)? else {
            continue;
        };
        let before = daemon.stats;
        let (lost, outcome) = daemon.handle(&r.value, r.publisher);
        if lost > 0 && before.gaps < REPORT_LIMIT {
            writeln!(
                err,
                "tp2p monitor: warning: {lost} event(s) lost before seq {} of publisher {:032x}",
                r.value.seq, r.publisher
            )
            .map_err(HostError::Output)?;
        }
        match outcome {
            Outcome::Progress(p) => {
                progress.send(p).map_err(ipc)?;
            }
            Outcome::Unknown => {
                if before.unknown < REPORT_LIMIT {
                    writeln!(
                        err,
                        "tp2p monitor: warning: event id {} (seq {}) is not in the vocabulary of {} events; ignored{}",
                        r.value.event,
                        r.value.seq,
                        task.vocabulary().len(),
                        if before.unknown + 1 == REPORT_LIMIT {
                            " (further unknown ids are only counted)"
                        } else {
                            ""
                        }
                    )
                    .map_err(HostError::Output)?;
                }
            }
        }
    }
}

/// Maps `names` through the vocabulary; fails on the first unknown one.
///
/// # Errors
/// [`IpcCmdError::UnknownEvent`] naming it and listing the vocabulary.
pub fn resolve(task: &Compiled, names: &[String]) -> Result<Vec<u16>, HostError> {
    names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            task.event(name)
                .filter(|e| !e.is_epsilon())
                .map(tp2p_monitor::Event::id)
                .ok_or_else(|| {
                    HostError::Ipc(IpcCmdError::UnknownEvent {
                        name: name.clone(),
                        position: i + 1,
                        known: task.vocabulary().join(", "),
                    })
                })
        })
        .collect()
}

/// `tp2p emit`: checks every name, then sends the events in order.
///
/// # Errors
/// Bad task file, unknown event names (exit 2, nothing sent); iceoryx2 failures.
pub fn emit_cmd(
    args: &EmitArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), HostError> {
    let loaded = export::read_task(&args.wfa)?;
    let task = task_name(&args.task)?;
    let ids = resolve(&loaded.task, &args.events)?;
    let node = Node::new(&format!("tp2p-emit-{task}")).map_err(ipc)?;
    let mut publisher = node.event_publisher(&task).map_err(ipc)?;
    let progress = node
        .progress_subscriber(&task, Wait::Blocking)
        .map_err(ipc)?;
    // Skip the history (an earlier event's progress).
    while progress.try_recv().map_err(ipc)?.is_some() {}
    let monitor_up = publisher.subscribers() > 0;
    if !monitor_up {
        writeln!(
            err,
            "tp2p emit: warning: no monitor is subscribed to {}; these events reach nobody",
            task.events_service()
        )
        .map_err(HostError::Output)?;
    }
    for (i, (name, &id)) in args.events.iter().zip(&ids).enumerate() {
        if i > 0 && args.interval_ms > 0 {
            std::thread::sleep(Duration::from_millis(args.interval_ms));
        }
        if stop_requested() {
            break;
        }
        let e = publisher.emit(id).map_err(ipc)?;
        writeln!(out, "sent seq {} {name} (id {id})", e.seq).map_err(HostError::Output)?;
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
            if let Some(r) = progress.recv_timeout(left).map_err(ipc)? {
                confirmed = r.value.event_seq == last;
            }
        }
        if !confirmed {
            writeln!(
                err,
                "tp2p emit: warning: no progress for seq {last} within {} ms",
                args.wait_ms
            )
            .map_err(HostError::Output)?;
        }
    }
    out.flush().map_err(HostError::Output)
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
pub fn watch_cmd(
    args: &WatchArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), HostError> {
    let loaded = args.wfa.as_deref().map(export::read_task).transpose()?;
    let task_file = loaded.as_ref().map(|l| &l.task);
    let task = task_name(&args.task)?;
    let node = Node::new(&format!("tp2p-watch-{task}")).map_err(ipc)?;
    let sub = node
        .progress_subscriber(&task, Wait::Blocking)
        .map_err(ipc)?;
    let tty = !args.json && std::io::stdout().is_terminal();
    writeln!(
        err,
        "tp2p watch: waiting for progress on {}",
        task.progress_service()
    )
    .map_err(HostError::Output)?;
    let mut last: Option<(u128, u64)> = None;
    let mut seen = 0u64;
    while args.count.is_none_or(|c| seen < c) {
        if stop_requested() {
            break;
        }
        let Some(r) = sub.recv_timeout(TICK * 4).map_err(ipc)? else {
            continue;
        };
        let p = r.value;
        let missed = match last {
            Some((publisher, seq)) if publisher == r.publisher => p.seq.saturating_sub(seq + 1),
            Some(_) => {
                writeln!(err, "tp2p watch: a new monitor instance is publishing")
                    .map_err(HostError::Output)?;
                0
            }
            None => 0,
        };
        last = Some((r.publisher, p.seq));
        seen += 1;
        let l = line(&p, task_file, missed);
        if args.json {
            let s = serde_json::to_string(&l).map_err(HostError::Json)?;
            writeln!(out, "{s}").map_err(HostError::Output)?;
        } else if tty {
            write!(out, "\r\x1b[2K{}", human(&l)).map_err(HostError::Output)?;
        } else {
            writeln!(out, "{}", human(&l)).map_err(HostError::Output)?;
        }
        out.flush().map_err(HostError::Output)?;
    }
    if tty {
        writeln!(out).map_err(HostError::Output)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_task() -> Compiled {
        export::compile_sequence(
            &["pickup_box".to_owned(), "open_door".to_owned()],
            &["pickup_ball".to_owned()],
            tp2p_monitor::Params::paper(),
        )
        .unwrap()
    }

    #[test]
    fn daemon_steps_flags_and_counts() {
        let t = paper_task();
        let mut d = Daemon::new(&t, RewardShaper::paper(1.0, 0.5).unwrap(), false);
        let ev = |seq, id| Event::new(seq, 7, id);
        let (_, o) = d.handle(&ev(0, 0), 1);
        let Outcome::Progress(p) = o else { panic!() };
        assert_eq!((p.progress, p.length, p.flags, p.reward), (1, 2, 0, 1.0));
        assert!((p.log_score - 1.25f64.ln()).abs() < 1e-12);
        // seq 1 and 2 lost; id 9 is outside the vocabulary of 3.
        let (lost, o) = d.handle(&ev(3, 9), 1);
        assert_eq!((lost, o), (2, Outcome::Unknown));
        let (_, o) = d.handle(&ev(4, 0), 1);
        let Outcome::Progress(p) = o else { panic!() };
        assert_eq!(p.flags, flags::DEVIATED | flags::GAP);
        assert_eq!((p.seq, p.event_seq, p.reward), (1, 4, -0.5));
        let (_, o) = d.handle(&ev(0, 1), 2);
        let Outcome::Progress(p) = o else { panic!() };
        assert_eq!(p.flags, flags::DONE);
        assert!((p.score() - 1.171875).abs() < 1e-12);
        assert_eq!(
            d.stats,
            MonitorStats {
                events: 4,
                published: 3,
                gaps: 1,
                lost: 2,
                unknown: 1,
                restarted: false
            }
        );
        // ε is never sent; if it arrives it is not a step of the task either.
        let (lost, o) = d.handle(&ev(5, u16::MAX), 1);
        assert_eq!((lost, o), (0, Outcome::Unknown));
        assert_eq!((d.stats.unknown, d.stats.published), (2, 3));
    }
}
