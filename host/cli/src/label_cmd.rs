//! `tp2p label` and `tp2p label-study`: the command-line side of `tp2p-label` (issue #12). A
//! person answers in a browser (the page server), in this terminal (`--tty`) or a simulated
//! human answers (`--simulate`, [`tp2p_label::simulated`]), all through the same [`Session`];
//! the answers are the dataset Algorithm 1 line 2 asks for. Exit codes as everywhere
//! (`crate::exit`).

use std::io::Write;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use tp2p_label::rollouts::RolloutSet;
use tp2p_label::server::{Event, REFUSALS_REPORTED, Server, new_token};
use tp2p_label::session::{check_gold_rate, run as run_session};
use tp2p_label::simulated::{Simulated, SimulatedHuman, answer_rng};
use tp2p_label::store::Store;
use tp2p_label::{Session, SessionConfig, Status, Stop};
use tp2p_prefs::Gold;

use crate::cli::{LabelArgs, LabelStudyArgs};
use crate::commands::line;
use crate::exit::{Output, Usage};
use crate::{label_study, label_tty, render};

/// One line saying where the session stands.
fn summary(s: &Status) -> String {
    let word = if s.leader.is_empty() {
        "(empty)".to_owned()
    } else {
        s.leader.join(" ")
    };
    let stop = match s.stop {
        Some(Stop::Confident) => "; stop rule met",
        Some(Stop::Budget) => "; budget spent",
        None => "",
    };
    format!(
        "{} answers, {} skipped, of {}; sigma_max candidate: {word} (P(best) {:.2}){stop}",
        s.answered, s.skipped, s.budget, s.p_best
    )
}

/// Writes one line to `w` and flushes it (the URL and progress lines are read while the
/// server runs, so they cannot wait in a buffer).
fn live(w: &mut dyn Write, text: &str) -> anyhow::Result<()> {
    writeln!(w, "{text}")
        .and_then(|()| w.flush())
        .map_err(Output)?;
    Ok(())
}

fn open_session(a: &LabelArgs, err: &mut dyn Write) -> anyhow::Result<(RolloutSet, Session)> {
    let set = RolloutSet::read(&a.rollouts)?;
    // Read before the answer file is opened (and made), so a bad gold file leaves no trace.
    let gold = a.gold.as_deref().map(Gold::read_path).transpose()?;
    if gold.is_some() {
        check_gold_rate(a.gold_rate).context("invalid --gold-rate")?;
    }
    let opened = Store::open(&a.out)?;
    let torn = opened.torn;
    let resumed = opened.records.len();
    let config = SessionConfig {
        strategy: a.strategy,
        budget: a.budget,
        stop_at: a.stop_at,
        seed: a.seed,
        // Leases keep tabs apart; one answerer in a terminal or a simulation needs none.
        lease_s: if a.simulate.is_some() || a.tty {
            f64::INFINITY
        } else {
            a.lease_s
        },
        // The page prefetches one pair beyond the shown one; a single answerer needs none.
        prefetch: if a.simulate.is_some() || a.tty { 1 } else { 2 },
    };
    let mut session = Session::new(&set.behaviours, opened, config)?;
    if let Some(gold) = gold {
        let source = gold.source.clone();
        let pairs = session.with_gold(gold, a.gold_rate)?;
        line(
            err,
            &format_args!(
                "gold questions: {pairs} pair(s) of {source} asked, at a rate of {}",
                a.gold_rate
            ),
        )?;
    }
    if let Some(t) = torn {
        line(
            err,
            &format_args!(
                "warning: {}:{}: a torn last line ({} bytes, an answer being written when the labeller stopped) was cut off",
                a.out.display(),
                t.line,
                t.bytes
            ),
        )?;
    }
    if resumed > 0 {
        let s = summary(&session.status());
        line(err, &format_args!("resuming {}: {s}", a.out.display()))?;
    }
    Ok((set, session))
}

/// The annotators' table (Crowd-BT's η on the answers, and gold accuracy) when there are gold
/// questions or several annotators.
fn annotators(session: &Session, a: &LabelArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let rows = session.annotators()?;
    if a.gold.is_none() && rows.len() < 2 {
        return Ok(());
    }
    let table = render::AnnotatorTable::new(&rows, a.gold.is_some(), false);
    write!(out, "{table}").map_err(Output)?;
    Ok(())
}

/// `tp2p label ROLLOUTS --out PREFS`.
pub(crate) fn label(a: &LabelArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    if !(a.stop_at > 0.0 && a.stop_at <= 1.0) {
        return Err(Usage(format!("--stop-at must be in (0, 1], got {}", a.stop_at)).into());
    }
    let (set, mut session) = open_session(a, err)?;
    if let Some(preset) = a.simulate {
        let mut who = Simulated::new(
            SimulatedHuman::preset(preset),
            set.hidden_returns()?,
            answer_rng(a.seed),
        );
        let status = run_session(&mut session, &mut who)?;
        line(out, &summary(&status))?;
        annotators(&session, a, out)?;
        return line(out, &format_args!("answers in {}", a.out.display()));
    }
    if a.tty {
        let status = label_tty::run(&mut session, &set, &a.annotator)?;
        line(out, &summary(&status))?;
        return annotators(&session, a, out);
    }
    serve(a, set, session, out, err)
}

fn serve(
    a: &LabelArgs,
    set: RolloutSet,
    session: Session,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> anyhow::Result<()> {
    let addr = a
        .listen
        .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], a.port)));
    if !addr.ip().is_loopback() {
        live(
            err,
            &format!(
                "warning: listening on {addr}: anyone who can reach this address and has the token can answer; the token travels unencrypted"
            ),
        )?;
    }
    let mut server = Server::bind(addr, new_token()?, a.annotator.clone(), session, set)?;
    live(out, &format!("label at {}", server.url()))?;
    live(out, &format!("operator view at {}", server.operator_url()))?;
    live(
        out,
        &format!(
            "answers go to {} (Ctrl-C to stop; every answer is already on disk)",
            a.out.display()
        ),
    )?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let mut told = false;
    // The server's loop cannot return an error: the first failed write is kept and returned.
    let mut failed: Option<anyhow::Error> = None;
    server.serve(&stop, |e| {
        let (what, s) = match e {
            Event::Answered(s) => ("answer".to_owned(), s),
            Event::Skipped(s) => ("skip".to_owned(), s),
            Event::Undone(id, s) => (format!("undo {id}"), s),
            Event::Refused { why, nth } => {
                let more = if *nth == REFUSALS_REPORTED {
                    " (further refusals are counted, not shown)"
                } else {
                    ""
                };
                // A closed stderr must not stop the labelling.
                let _ = live(err, &format!("refused a request: {why}{more}"));
                return;
            }
        };
        let mut text = format!("{what}: {}", summary(s));
        if s.stop.is_some() && !told {
            text.push_str("\nthe stop rule is met; Ctrl-C to finish");
            told = true;
        }
        if let Err(e) = live(out, &text)
            && failed.is_none()
        {
            failed = Some(e);
            stop.store(true, Ordering::Relaxed);
        }
    });
    if let Some(e) = failed {
        return Err(e);
    }
    if server.refused() > 0 {
        let _ = live(
            err,
            &format!("refused {} request(s) in all", server.refused()),
        );
    }
    live(out, &summary(&server.status()))?;
    server.with_session(|s| annotators(s, a, out))
}

/// `tp2p label-study`.
pub(crate) fn study(
    a: &LabelStudyArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> anyhow::Result<()> {
    label_study::run(a, out, err)
}
