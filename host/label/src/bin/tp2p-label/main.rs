//! `tp2p-label`: the command line of the labelling tool (`tp2p label` and `tp2p label-study`
//! once the CLI crate of issue #10 depends on `tp2p-label`). Exit codes: 0 success, 1 runtime
//! failure, 2 bad usage or bad input.

mod study;
mod tty;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tp2p_host::pipeline::human::{Answer, Preset, SimulatedHuman};
use tp2p_host::pipeline::rollouts::Rollout;
use tp2p_label::rollouts::{RolloutSet, RolloutsError};
use tp2p_label::server::{Event, Server, new_token};
use tp2p_label::session::{Answerer, SessionError, run};
use tp2p_label::store::{Store, StoreError};
use tp2p_label::{Session, SessionConfig, Status, Stop, Strategy, Verdict};

#[derive(Parser)]
#[command(
    name = "tp2p-label",
    version,
    about = "A person judges pairs of behaviours; answers are durable; the most useful pair is asked next"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Label the rollouts of ROLLOUTS.jsonl in a browser (default), a terminal (--tty) or with a simulated human (--simulate).
    Label(LabelArgs),
    /// Compare the strategies with simulated humans (accuracy of sigma_max vs budget).
    Study(study::StudyArgs),
}

#[derive(clap::Args)]
struct LabelArgs {
    /// The candidate behaviours (`tp2p-rollout/1`, e.g. `tp2p demo`'s rollouts.jsonl).
    rollouts: PathBuf,
    /// The answer file (preference dataset, JSON Lines); resumed if it exists.
    #[arg(long)]
    out: PathBuf,
    /// Pair selection.
    #[arg(long, value_enum, default_value_t = Strategy::Auto)]
    strategy: Strategy,
    /// Questions at most.
    #[arg(long, default_value_t = 15)]
    budget: usize,
    /// `auto` stops when the sigma_max candidate's P(best) reaches this.
    #[arg(long, default_value_t = 0.9)]
    stop_at: f64,
    /// Seed of pair choice and sides.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Who answers (written with every answer; the page can change it).
    #[arg(long, default_value = "person")]
    annotator: String,
    /// Listen on this address instead of 127.0.0.1 (prints a warning).
    #[arg(long)]
    listen: Option<SocketAddr>,
    /// Port on 127.0.0.1 (0: a free one).
    #[arg(long, default_value_t = 0)]
    port: u16,
    /// Seconds a question stays reserved for the tab that got it.
    #[arg(long, default_value_t = 120.0)]
    lease_s: f64,
    /// Label in this terminal instead of a browser.
    #[arg(long, conflicts_with = "simulate")]
    tty: bool,
    /// Answer with a simulated human (the demo's presets) through the same session code.
    #[arg(long, value_parser = parse_preset)]
    simulate: Option<Preset>,
}

fn parse_preset(s: &str) -> Result<Preset, String> {
    Preset::ALL
        .into_iter()
        .find(|p| p.name() == s)
        .ok_or_else(|| {
            let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
            format!("expected one of {}", names.join(", "))
        })
}

/// The simulated human of `tp2p demo`, answering about rollouts by id.
pub(crate) struct Simulated<'a> {
    pub(crate) human: SimulatedHuman,
    pub(crate) rollouts: &'a [Rollout],
    pub(crate) rng: ChaCha8Rng,
}

impl Answerer for Simulated<'_> {
    fn annotator(&self) -> String {
        format!("simulated-{}", self.human.preset.name())
    }

    fn answer(&mut self, left: usize, right: usize) -> Verdict {
        let find = |id: usize| self.rollouts.iter().find(|r| r.id == id);
        let (Some(a), Some(b)) = (find(left), find(right)) else {
            return Verdict::Skip;
        };
        match self.human.answer(a, b, &mut self.rng) {
            Answer::First => Verdict::Left,
            Answer::Second => Verdict::Right,
            Answer::Tie => Verdict::Equal,
            Answer::Skip => Verdict::Skip,
        }
    }
}

/// An error and whether the input was at fault (exit 2).
struct Failure {
    error: anyhow::Error,
    bad_input: bool,
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Self {
            error: e.into(),
            bad_input: false,
        }
    }
}

fn bad_input(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        error: e.into(),
        bad_input: true,
    }
}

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

fn open_session(args: &LabelArgs) -> Result<(RolloutSet, Session), Failure> {
    let set = RolloutSet::read(&args.rollouts).map_err(|e| match e {
        RolloutsError::Io { .. } => Failure::from(e),
        _ => bad_input(e),
    })?;
    let opened = Store::open(&args.out).map_err(|e| match e {
        StoreError::Line { .. } => bad_input(e),
        StoreError::Io { .. } => Failure::from(e),
    })?;
    let torn = opened.torn;
    let resumed = opened.records.len();
    let config = SessionConfig {
        strategy: args.strategy,
        budget: args.budget,
        stop_at: args.stop_at,
        seed: args.seed,
        lease_s: args.lease_s,
        prefetch: if args.simulate.is_some() || args.tty {
            1
        } else {
            2
        },
    };
    let session = Session::new(&set.behaviours, opened, config).map_err(|e| match e {
        SessionError::Resume { .. } => bad_input(e),
        _ => Failure::from(e),
    })?;
    if let Some(t) = torn {
        eprintln!(
            "warning: {}:{}: a torn last line ({} bytes, an answer being written when the labeller stopped) was cut off",
            args.out.display(),
            t.line,
            t.bytes
        );
    }
    if resumed > 0 {
        eprintln!(
            "resuming {}: {}",
            args.out.display(),
            summary(&session.status())
        );
    }
    Ok((set, session))
}

fn label(args: &LabelArgs) -> Result<(), Failure> {
    if !(args.stop_at > 0.0 && args.stop_at <= 1.0) {
        return Err(bad_input(anyhow::anyhow!(
            "--stop-at must be in (0, 1], got {}",
            args.stop_at
        )));
    }
    let (set, mut session) = open_session(args)?;
    if let Some(preset) = args.simulate {
        let mut who = Simulated {
            human: SimulatedHuman::preset(preset),
            rollouts: &set.rollouts,
            rng: {
                // Its own stream: shares no draws with the session's choices.
                let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
                rng.set_stream(2);
                rng
            },
        };
        let status = run(&mut session, &mut who)?;
        println!("{}", summary(&status));
        println!("answers in {}", args.out.display());
        return Ok(());
    }
    if args.tty {
        let status = tty::run(&mut session, &set, &args.annotator)?;
        println!("{}", summary(&status));
        return Ok(());
    }
    serve(args, set, session)
}

fn serve(args: &LabelArgs, set: RolloutSet, session: Session) -> Result<(), Failure> {
    let addr = args
        .listen
        .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], args.port)));
    if !addr.ip().is_loopback() {
        eprintln!(
            "warning: listening on {addr}: anyone who can reach this address and has the token can answer; the token travels unencrypted"
        );
    }
    let mut server = Server::bind(addr, new_token()?, args.annotator.clone(), session, set)?;
    println!("label at {}", server.url());
    println!(
        "answers go to {} (Ctrl-C to stop; every answer is already on disk)",
        args.out.display()
    );
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let mut told = false;
    server.serve(&stop, |e| match e {
        Event::Answered(s) | Event::Skipped(s) | Event::Undone(s) => {
            let what = match e {
                Event::Undone(_) => "undo",
                Event::Skipped(_) => "skip",
                _ => "answer",
            };
            println!("{what}: {}", summary(s));
            if s.stop.is_some() && !told {
                println!("the stop rule is met; Ctrl-C to finish");
                told = true;
            }
        }
        Event::Refused(why) => eprintln!("refused a request: {why}"),
    });
    println!("{}", summary(&server.session().status()));
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Label(a) => label(a),
        Command::Study(a) => study::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(if f.bad_input { 2 } else { 1 })
        }
    }
}
