//! The monitor daemon's logic (`tp2p monitor`): step the accepting monitor of Def. 4.3 on every
//! event of `tp2p/<task>/events`, count gaps and unknown ids, and build the progress to publish
//! with the shaping term of Def. 4.7 (or the potential-based rule). The transport loop, signals
//! and messages belong to the command; this is the part tests drive directly.
//!
//! Restarts: the daemon holds an exclusive lock on `<root-path>/tp2p-<task>.monitor` (the
//! iceoryx2 config's `root-path`, [`Marker`]) and writes its pid there; a clean exit empties the
//! file. A daemon that finds the file non-empty knows its predecessor died without shutting
//! down and sets [`flags::RESTARTED`] on all its progress. The lock also refuses a second daemon
//! for the same task.

use std::collections::HashMap;
use std::fs::{File, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use tp2p_monitor::{EnvStep, Monitor, ProductRule, RewardShaper, StepKind, UnknownEvent};

use crate::{Event, Progress, Task, flags};

/// Why the daemon's lock file could not be taken.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DaemonError {
    /// Another process of the same role runs for this task.
    #[error("another tp2p {role} (pid {pid}) is running for task {task:?} (lock {})", path.display())]
    AlreadyRunning {
        /// Whose lock it is.
        role: Role,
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

/// What the daemon counted; printed on stderr when it stops.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MonitorStats {
    /// Events received.
    pub events: u64,
    /// Progress samples published.
    pub published: u64,
    /// Gaps in event seq (each one or more lost events).
    pub gaps: u64,
    /// Events lost in those gaps.
    pub lost: u64,
    /// Events whose id is outside the vocabulary (or ε): counted; stepped as off-task
    /// ([`tp2p_monitor::Event::OTHER`]) under [`UnknownEvent::OffTask`], else not stepped.
    pub unknown: u64,
    /// Whether this instance found a crashed predecessor.
    pub restarted: bool,
}

/// Who holds a [`Marker`]: one process of each role per task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Role {
    /// The monitor daemon (`tp2p-<task>.monitor`).
    Monitor,
    /// The Zenoh bridge (`tp2p-<task>.bridge`).
    Bridge,
}

impl Role {
    /// The marker file's extension and the role's name in messages.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Monitor => "monitor",
            Self::Bridge => "bridge",
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The lock and restart marker of one task's daemon (or bridge).
pub struct Marker {
    file: File,
    path: PathBuf,
}

impl Marker {
    /// Locks the marker; `Ok((marker, previous instance crashed))`.
    ///
    /// # Errors
    /// [`DaemonError::AlreadyRunning`] while another daemon holds it, [`DaemonError::Lock`]
    /// if the file cannot be used.
    pub fn acquire(dir: &Path, task: &Task) -> Result<(Self, bool), DaemonError> {
        Self::acquire_as(dir, task, Role::Monitor)
    }

    /// [`Marker::acquire`] for `role`: `<dir>/tp2p-<task>.<role>`.
    ///
    /// # Errors
    /// As [`Marker::acquire`].
    pub fn acquire_as(dir: &Path, task: &Task, role: Role) -> Result<(Self, bool), DaemonError> {
        let path = dir.join(format!("tp2p-{task}.{role}"));
        let lock_err = |source| DaemonError::Lock {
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
                return Err(DaemonError::AlreadyRunning {
                    role,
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

    /// A start that failed before serving anything (a port in use, a second bridge): leaves
    /// the marker as if this instance had not run. It is emptied, unless it still has to
    /// report the predecessor's crash (`crashed`, from [`Marker::acquire`]), which the next
    /// start must see.
    ///
    /// # Errors
    /// As [`Marker::release`].
    pub fn give_up(self, crashed: bool) -> Result<(), DaemonError> {
        if crashed { Ok(()) } else { self.release() }
    }

    /// Runs `start`, the set-up after the marker is taken; if it fails, gives the marker up
    /// ([`Marker::give_up`]) and returns the start's error (the one worth reporting).
    ///
    /// # Errors
    /// `start`'s.
    pub fn start<T, E>(
        self,
        crashed: bool,
        start: impl FnOnce() -> Result<T, E>,
    ) -> Result<(Self, T), E> {
        match start() {
            Ok(t) => Ok((self, t)),
            Err(e) => {
                // Best effort: the file was writable a moment ago, when it was taken.
                let _ = self.give_up(crashed);
                Err(e)
            }
        }
    }

    /// A clean exit: empty the marker (the lock goes with the file handle).
    ///
    /// # Errors
    /// [`DaemonError::Lock`] if the file cannot be emptied.
    pub fn release(self) -> Result<(), DaemonError> {
        self.file.set_len(0).map_err(|source| DaemonError::Lock {
            path: self.path.clone(),
            source,
        })
    }
}

/// The daemon's per-event logic, separate from the transport so it can be tested directly.
pub struct Daemon<const L: usize> {
    monitor: Monitor<L>,
    rule: ProductRule,
    unknown: UnknownEvent,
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
    /// The id is outside the vocabulary and the rule ignores or refuses it (or it is ε):
    /// counted, nothing published.
    Unknown,
}

impl<const L: usize> Daemon<L> {
    /// A daemon stepping `monitor` (usually at progress 0); `restarted` flags all its progress.
    /// Ids outside the vocabulary are off-task ([`Daemon::with_unknown`] changes that).
    pub fn new(monitor: Monitor<L>, shaper: RewardShaper, restarted: bool) -> Self {
        Self {
            monitor,
            rule: ProductRule::new(Some(shaper), false),
            unknown: UnknownEvent::OffTask,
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

    /// Ids outside the task's vocabulary follow `unknown`: off-task (stepped as
    /// [`tp2p_monitor::Event::OTHER`], published with [`flags::DEVIATED`]), or ignored / refused
    /// (counted, not published). Either way [`MonitorStats::unknown`] counts them.
    #[must_use]
    pub fn with_unknown(mut self, unknown: UnknownEvent) -> Self {
        self.unknown = unknown;
        self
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
        // ε is never sent; if it arrives it is not a step of the task. An id past the
        // vocabulary is a name the task does not know: the rule decides.
        let known = e
            .index()
            .is_some_and(|i| i < usize::from(self.monitor.wfa().n_events()));
        if !known {
            self.stats.unknown += 1;
        }
        let e = if known || e.is_other() {
            Some(e)
        } else if e.is_epsilon() {
            None
        } else {
            self.unknown.resolve(None).filter(|r| !r.is_epsilon())
        };
        let Some(p) = e.and_then(|e| {
            self.rule
                .step(&mut self.monitor, e, EnvStep::running(0.0))
                .ok()
        }) else {
            return (lost, Outcome::Unknown);
        };
        let (step, reward) = (p.step, p.reward.shaping);
        let n = self.monitor.len();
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

/// Another daemon or an unusable lock file: the run's (try again when it stops).
impl tp2p_fault::Classify for DaemonError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Run
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_monitor() -> Monitor<4> {
        // Example 2 over {pickup_box, open_door, pickup_ball}.
        let sigma = [tp2p_monitor::Event::new(0), tp2p_monitor::Event::new(1)];
        tp2p_monitor::AcceptingWfa::<4>::new(&sigma, 3, tp2p_monitor::Params::paper())
            .unwrap()
            .monitor()
    }

    #[test]
    fn daemon_steps_flags_and_counts() {
        let mut d = Daemon::new(
            paper_monitor(),
            RewardShaper::paper(1.0, 0.5).unwrap(),
            false,
        )
        .with_unknown(UnknownEvent::Ignore);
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

    #[test]
    fn a_start_given_up_leaves_the_marker_as_it_found_it() {
        let dir = std::env::temp_dir().join(format!("tp2p-markers-{}", std::process::id()));
        let task = Task::new("markers").unwrap();
        let acquire = || Marker::acquire(&dir, &task).unwrap();
        // A clean first start that gives up: the next start sees no crash.
        let (m, crashed) = acquire();
        assert!(!crashed);
        m.give_up(crashed).unwrap();
        let (m, crashed) = acquire();
        assert!(!crashed);
        // Dropped without release (a crash): the next start sees it ...
        drop(m);
        let (m, crashed) = acquire();
        assert!(crashed);
        // ... and a start that gives up keeps it for the one after.
        m.give_up(crashed).unwrap();
        let (m, crashed) = acquire();
        assert!(crashed);
        m.release().unwrap();
        assert!(!acquire().1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn ids_outside_the_vocabulary_follow_the_rule() {
        let ev = |seq, id| Event::new(seq, 7, id);
        for rule in UnknownEvent::ALL {
            let mut d = Daemon::new(
                paper_monitor(),
                RewardShaper::paper(1.0, 0.5).unwrap(),
                false,
            )
            .with_unknown(rule);
            let (_, o) = d.handle(&ev(0, 9), 1);
            match (rule, o) {
                (UnknownEvent::OffTask, Outcome::Progress(p)) => {
                    assert_eq!(
                        (p.flags, p.reward, p.progress, p.event),
                        (flags::DEVIATED, -0.5, 0, 9)
                    );
                    assert!((p.log_score - 0.75f64.ln()).abs() < 1e-12);
                }
                (UnknownEvent::Ignore | UnknownEvent::Error, Outcome::Unknown) => {}
                other => panic!("{other:?}"),
            }
            assert_eq!(d.stats.unknown, 1, "{rule}");
        }
    }
}
