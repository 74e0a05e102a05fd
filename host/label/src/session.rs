//! A labelling session, independent of how the questions reach a person (page, terminal or a
//! simulated human): candidate words, the posterior, the strategy, the stop rule, leases per
//! annotator and the durable answer file.
//!
//! A question is a pair of rollouts with different words (Alg. 1 line 2), shown left and
//! right in random order; its id is `q<k>:r<left>-r<right>` as in `tp2p demo`'s prefs. An
//! answer is appended to the file and synced before [`Session::answer`] returns, so whatever
//! the caller shows next comes after the answer is safe. A question handed out is a *lease*
//! of its client (a browser tab): others get different pairs while it is open
//! ([`SessionConfig::lease_s`], as rl-teacher's two minutes).

use std::collections::{HashMap, HashSet};

use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tp2p_bt::{AnnotatorSummary, FitParams, GoldCheck, Model, RankError, SummaryOptions};
use tp2p_prefs::{Dataset, DatasetBuilder, DatasetError, Gold, NewJudgment};

use crate::posterior::{Outcome, Posterior};
use crate::rollouts::Behaviour;
use crate::store::{
    CannotTellRecord, JudgmentRecord, Opened, Record, Retraction, Store, StoreError,
};
use crate::strategy::{Context, Strategy, ordered};

/// How a session asks and when it stops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SessionConfig {
    /// Pair selection.
    pub strategy: Strategy,
    /// Questions at most (answers and skips).
    pub budget: usize,
    /// `auto` stops when the leader's P(best) reaches this.
    pub stop_at: f64,
    /// Seeds pair choice and sides.
    pub seed: u64,
    /// Seconds after which an unanswered question is no longer reserved for its client.
    pub lease_s: f64,
    /// Questions handed to a client at once (the one shown and those prefetched).
    pub prefetch: usize,
}

impl Default for SessionConfig {
    /// `auto`, the paper's 15 answers, stop at 0.9, seed 0, 120 s leases, 2 questions per client.
    fn default() -> Self {
        Self {
            strategy: Strategy::Auto,
            budget: 15,
            stop_at: 0.9,
            seed: 0,
            lease_s: 120.0,
            prefetch: 2,
        }
    }
}

/// An answer to "which is better?".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// The left behaviour is better.
    Left,
    /// The right behaviour is better.
    Right,
    /// Equally good (a tie).
    Equal,
    /// Can't tell: a can't-tell record is written (no judgment), and the question counts
    /// against the budget.
    Skip,
}

/// A question handed to a client.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Question {
    /// Its lease, quoted in the answer.
    pub lease: u64,
    /// Question number `k` of the id `q<k>:...`.
    pub q: usize,
    /// Rollout id shown on the left.
    pub left: usize,
    /// Rollout id shown on the right.
    pub right: usize,
}

/// Why a session asks no more.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// The leader's P(best) reached the threshold (`auto` only).
    Confident,
    /// The budget is spent.
    Budget,
}

/// Where a session stands.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Status {
    /// Judgments in the file (retracted ones excluded).
    pub answered: usize,
    /// Can't-tell answers in the file (retracted ones excluded).
    pub skipped: usize,
    /// The budget.
    pub budget: usize,
    /// The current `sigma_max` candidate (the posterior's leader).
    pub leader: Vec<String>,
    /// Its P(best).
    pub p_best: f64,
    /// Why no more questions are asked, if so.
    pub stop: Option<Stop>,
    /// Candidate words.
    pub words: usize,
}

/// Errors of a session.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The answer file failed; the answer was not acknowledged.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// An answer quoted a lease that is not open (answered already, or never given).
    #[error("no open question with lease {0}")]
    UnknownLease(u64),
    /// An answer quoted a lease handed to another client (tab).
    #[error("the question with lease {0} was handed to another client")]
    NotYours(u64),
    /// An answer quoted a lease that expired (the question may be someone else's now).
    #[error("the question with lease {lease} expired after {lease_s} s; a new one is asked")]
    Expired {
        /// The lease.
        lease: u64,
        /// The lease time.
        lease_s: f64,
    },
    /// The budget is spent: no more answers are written.
    #[error("the budget of {0} questions is spent; no more answers are written")]
    BudgetSpent(usize),
    /// A gold-question rate outside (0, 1].
    #[error("the rate of gold questions must be in (0, 1], found {0}")]
    GoldRate(f64),
    /// No gold pair compares two words of these rollouts.
    #[error(
        "{source_name}: none of its {pairs} gold pair(s) compares two words of these rollouts \
         (gold questions are asked about the session's own behaviours)"
    )]
    NoGoldPairs {
        /// The gold file.
        source_name: String,
        /// Its pairs.
        pairs: usize,
    },
    /// The answer file does not fit these rollouts.
    #[error("{path}:{line}: {message}")]
    Resume {
        /// The answer file.
        path: String,
        /// 1-based line.
        line: usize,
        /// What does not fit.
        message: String,
    },
}

/// An answer in the file: a judgment, or "can't tell" about `outcome`'s two words (left as
/// winner).
#[derive(Debug, Clone)]
struct Given {
    outcome: Outcome,
    judged: bool,
    id: String,
    annotator: Option<String>,
    time_s: Option<f64>,
}

#[derive(Debug, Clone)]
struct Lease {
    question: Question,
    client: String,
    issued: f64,
    /// Sort key among a client's questions (a re-asked question after undo comes first).
    order: i64,
}

/// A labelling session.
#[derive(Debug)]
pub struct Session {
    words: Vec<Vec<String>>,
    members: Vec<Vec<usize>>,
    word_of: HashMap<usize, usize>,
    store: Store,
    config: SessionConfig,
    rng: ChaCha8Rng,
    posterior: Posterior,
    p_best: Vec<f64>,
    live: Vec<Given>,
    next_q: usize,
    next_lease: u64,
    leases: Vec<Lease>,
    shown: HashMap<usize, usize>,
    gold: Option<GoldQuestions>,
}

/// Gold questions mixed into every client's questions ([`Session::with_gold`]).
#[derive(Debug)]
struct GoldQuestions {
    gold: Gold,
    /// The gold pairs both of whose words are candidates (word indices).
    pairs: Vec<(usize, usize)>,
    /// Probability that a new question is a gold one.
    rate: f64,
    /// Gold questions handed to each client, per pair.
    given: HashMap<String, Vec<usize>>,
}

/// `q<k>:r<a>-r<b>` → `(k, a, b)`.
fn parse_id(id: &str) -> Option<(usize, usize, usize)> {
    let rest = id.strip_prefix('q')?;
    let (k, pair) = rest.split_once(":r")?;
    let (a, b) = pair.split_once("-r")?;
    Some((k.parse().ok()?, a.parse().ok()?, b.parse().ok()?))
}

impl Session {
    /// A session over `behaviours` writing to the opened answer file, resuming from the
    /// records already in it.
    ///
    /// # Errors
    /// [`SessionError::Resume`] when a judgment in the file compares words that are not
    /// among the behaviours', or a retraction names no earlier judgment.
    pub fn new(
        behaviours: &[Behaviour],
        opened: Opened,
        config: SessionConfig,
    ) -> Result<Self, SessionError> {
        let mut words: Vec<Vec<String>> = Vec::new();
        let mut members: Vec<Vec<usize>> = Vec::new();
        let mut word_of = HashMap::new();
        for b in behaviours {
            let w = if let Some(i) = words.iter().position(|w| *w == b.word) {
                i
            } else {
                words.push(b.word.clone());
                members.push(Vec::new());
                words.len() - 1
            };
            if let Some(m) = members.get_mut(w) {
                m.push(b.id);
            }
            word_of.insert(b.id, w);
        }
        let n = words.len();
        let mut s = Self {
            words,
            members,
            word_of,
            store: opened.store,
            config,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            posterior: Posterior::new(n),
            p_best: Vec::new(),
            live: Vec::new(),
            next_q: 1,
            next_lease: 1,
            leases: Vec::new(),
            shown: HashMap::new(),
            gold: None,
        };
        for (line, record) in opened.records {
            s.replay(line, record)?;
        }
        // Only now that the file fits these rollouts is a torn tail cut off.
        s.store.repair()?;
        s.refit();
        Ok(s)
    }

    fn replay(&mut self, line: usize, record: Record) -> Result<(), SessionError> {
        let bad = |message: String| SessionError::Resume {
            path: self.store.path().to_owned(),
            line,
            message,
        };
        let (words, tie, judged, id, annotator, time_s) = match record {
            Record::Retract(r) => {
                let Some(i) = self.live.iter().rposition(|g| g.id == r.retract) else {
                    return Err(bad(format!(
                        "retraction of {:?}, which no earlier answer has",
                        r.retract
                    )));
                };
                self.live.remove(i);
                return Ok(());
            }
            Record::Judgment(a) => {
                let words = (a.preferred, a.rejected);
                (words, a.tie, true, a.id, a.annotator, a.time_s)
            }
            Record::CannotTell(c) => (c.cannot_tell, false, false, c.id, c.annotator, c.time_s),
        };
        let find = |w: &[String]| self.words.iter().position(|x| x.as_slice() == w);
        let (Some(p), Some(q)) = (find(&words.0), find(&words.1)) else {
            return Err(bad(
                "an answer about a word none of the rollouts shows (another rollouts file?)"
                    .to_owned(),
            ));
        };
        let id = id.unwrap_or_default();
        if let Some((k, l, r)) = parse_id(&id) {
            self.next_q = self.next_q.max(k + 1);
            *self.shown.entry(l).or_default() += 1;
            *self.shown.entry(r).or_default() += 1;
        }
        self.live.push(Given {
            outcome: Outcome {
                winner: p,
                loser: q,
                tie,
            },
            judged,
            id,
            annotator,
            time_s,
        });
        Ok(())
    }

    /// Rebuilds the posterior from the live answers (after undo or resume).
    fn refit(&mut self) {
        let judged = self.live.iter().filter(|g| g.judged).map(|g| g.outcome);
        self.posterior = Posterior::from_outcomes(self.words.len(), judged);
        self.p_best = self.posterior.p_best();
    }

    /// The judgments given so far (retracted ones excluded) as a dataset named `source`, built
    /// in memory under the dataset readers' rules: the judgments `tp2p infer` reads from the
    /// answer file. Can't-tell answers are not in it (Bradley–Terry never ranks them; the
    /// answer file keeps them). `Ok(None)` without judgments.
    ///
    /// # Errors
    /// [`DatasetError`] if the dataset rules refuse a judgment (a word compared with itself
    /// cannot be asked, so only on a bug).
    pub fn dataset(&self, source: &str) -> Result<Option<Dataset>, DatasetError> {
        let mut data = DatasetBuilder::new(source);
        let word = |w: usize| self.words.get(w).map_or(&[][..], Vec::as_slice);
        for g in self.live.iter().filter(|g| g.judged) {
            data.push(&NewJudgment {
                preferred: word(g.outcome.winner),
                rejected: word(g.outcome.loser),
                tie: g.outcome.tie,
                annotator: g.annotator.as_deref(),
                time_s: g.time_s,
                id: Some(&g.id),
            })?;
        }
        (!data.is_empty()).then(|| data.build()).transpose()
    }

    /// Mixes the questions of `gold` whose two words are candidates into every client's
    /// questions: each new question is a gold one with probability `rate` (drawn from the
    /// session's seeded stream), the gold pair that client was given least often. Gold
    /// questions are asked, answered, written and counted against the budget like any other,
    /// and their answers are ordinary evidence: they are real answers about real pairs.
    /// Returns how many gold pairs are asked.
    ///
    /// # Errors
    /// [`SessionError::GoldRate`] for a rate outside (0, 1], [`SessionError::NoGoldPairs`]
    /// when no gold pair compares two candidate words.
    pub fn with_gold(&mut self, gold: Gold, rate: f64) -> Result<usize, SessionError> {
        check_gold_rate(rate)?;
        let find = |w: &[String]| self.words.iter().position(|x| x.as_slice() == w);
        let pairs: Vec<(usize, usize)> = gold
            .pairs
            .iter()
            .filter_map(|p| Some((find(&p.better)?, find(&p.worse)?)))
            .collect();
        if pairs.is_empty() {
            return Err(SessionError::NoGoldPairs {
                source_name: gold.source,
                pairs: gold.pairs.len(),
            });
        }
        let n = pairs.len();
        self.gold = Some(GoldQuestions {
            gold,
            pairs,
            rate,
            given: HashMap::new(),
        });
        Ok(n)
    }

    /// The annotators so far, as `tp2p infer --model crowd-bt --gold` reports them on the
    /// answer file: judgments, Crowd-BT's reliability `η`, agreement with the consensus, and
    /// the gold accuracy when the session has gold questions. Empty without judgments.
    ///
    /// # Errors
    /// [`RankError`] if the fit fails (on a bug: the session's data always has a MAP fit).
    pub fn annotators(&self) -> Result<Vec<AnnotatorSummary>, RankError> {
        let Ok(Some(d)) = self.dataset("answers") else {
            return Ok(Vec::new());
        };
        let check = self.gold.as_ref().map(|g| GoldCheck {
            gold: &g.gold,
            screen: None,
        });
        // Only the η are wanted: few draws, no prior sweep.
        let options = SummaryOptions {
            draws: 1000,
            sensitivity: false,
            ..SummaryOptions::default()
        };
        let params = FitParams::default();
        let r = tp2p_bt::rank_checked(&d, Model::CrowdBt, &params, &options, check.as_ref())?;
        Ok(r.annotators)
    }

    /// The candidate words, by word index.
    pub fn words(&self) -> &[Vec<String>] {
        &self.words
    }

    /// The word index of rollout `id`.
    pub fn word_of(&self, id: usize) -> Option<usize> {
        self.word_of.get(&id).copied()
    }

    /// The settings.
    pub fn config(&self) -> &SessionConfig {
        &self.config
    }

    /// The answer file.
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// The posterior.
    pub fn posterior(&self) -> &Posterior {
        &self.posterior
    }

    /// Questions used: judgments and can't-tells in the file.
    fn used(&self) -> usize {
        self.live.len()
    }

    /// Judgments in the file.
    fn answered(&self) -> usize {
        self.live.iter().filter(|g| g.judged).count()
    }

    /// The leader's word index and P(best).
    fn leader(&self) -> (usize, f64) {
        let i = self.posterior.leader().unwrap_or(0);
        (i, self.p_best.get(i).copied().unwrap_or(0.0))
    }

    /// Why no more questions are asked, if so.
    pub fn stop(&self) -> Option<Stop> {
        let (_, p) = self.leader();
        if self.config.strategy.stops_early() && self.answered() > 0 && p >= self.config.stop_at {
            Some(Stop::Confident)
        } else if self.used() >= self.config.budget {
            Some(Stop::Budget)
        } else {
            None
        }
    }

    /// Where the session stands.
    pub fn status(&self) -> Status {
        let (i, p) = self.leader();
        Status {
            answered: self.answered(),
            skipped: self.used() - self.answered(),
            budget: self.config.budget,
            leader: self.words.get(i).cloned().unwrap_or_default(),
            p_best: p,
            stop: self.stop(),
            words: self.words.len(),
        }
    }

    fn open(&self, now: f64) -> impl Iterator<Item = &Lease> {
        let lease_s = self.config.lease_s;
        self.leases.iter().filter(move |l| now - l.issued < lease_s)
    }

    /// Drops the leases that expired by `now`: their questions are nobody's any more.
    fn drop_expired(&mut self, now: f64) {
        let lease_s = self.config.lease_s;
        self.leases.retain(|l| now - l.issued < lease_s);
    }

    /// The open questions of `client`, topped up to [`SessionConfig::prefetch`] while the
    /// budget and the stop rule allow; the first is the one to show. Expired leases are
    /// dropped first (of every client).
    pub fn questions(&mut self, client: &str, now: f64) -> Vec<Question> {
        self.drop_expired(now);
        let mine = self.leases.iter().filter(|l| l.client == client).count();
        let out_there = self.open(now).count();
        let room = self.config.budget.saturating_sub(self.used() + out_there);
        let want = self.config.prefetch.saturating_sub(mine).min(room);
        if self.stop().is_none() {
            for _ in 0..want {
                let Some(q) = self.ask(client, now) else {
                    break;
                };
                let order = i64::try_from(q.lease).unwrap_or(i64::MAX);
                self.leases.push(Lease {
                    question: q,
                    client: client.to_owned(),
                    issued: now,
                    order,
                });
            }
        }
        let mut mine: Vec<&Lease> = self.leases.iter().filter(|l| l.client == client).collect();
        mine.sort_by_key(|l| l.order);
        mine.into_iter().map(|l| l.question.clone()).collect()
    }

    /// Chooses a new question for `client`: a gold one at the gold rate, else the strategy's.
    fn ask(&mut self, client: &str, now: f64) -> Option<Question> {
        let (a, b) = match self.gold_pair(client) {
            Some(pair) => pair,
            None => self.choose(now)?,
        };
        self.question(a, b)
    }

    /// A gold pair for `client` with probability the gold rate: the one given to it least
    /// often (the first of those in file order).
    fn gold_pair(&mut self, client: &str) -> Option<(usize, usize)> {
        let g = self.gold.as_mut()?;
        if !self.rng.random_bool(g.rate) {
            return None;
        }
        let given = g
            .given
            .entry(client.to_owned())
            .or_insert_with(|| vec![0; g.pairs.len()]);
        let least = given.iter().copied().min()?;
        let k = given.iter().position(|&n| n == least)?;
        if let Some(n) = given.get_mut(k) {
            *n += 1;
        }
        g.pairs.get(k).copied()
    }

    /// The strategy's pair of words.
    fn choose(&mut self, now: f64) -> Option<(usize, usize)> {
        let n = self.words.len();
        let mut compared = vec![0usize; n];
        let mut asked: HashMap<(usize, usize), usize> = HashMap::new();
        let pairs_out: Vec<(usize, usize)> = self
            .open(now)
            .filter_map(|l| {
                Some((
                    self.word_of(l.question.left)?,
                    self.word_of(l.question.right)?,
                ))
            })
            .collect();
        let given = self
            .live
            .iter()
            .map(|g| (g.outcome.winner, g.outcome.loser));
        for (a, b) in given.chain(pairs_out.iter().copied()) {
            for w in [a, b] {
                if let Some(c) = compared.get_mut(w) {
                    *c += 1;
                }
            }
            *asked.entry(ordered(a, b)).or_default() += 1;
        }
        let busy: HashSet<(usize, usize)> = pairs_out.iter().map(|&(a, b)| ordered(a, b)).collect();
        let ctx = Context {
            posterior: &self.posterior,
            p_best: &self.p_best,
            compared: &compared,
            asked: &asked,
            busy: &busy,
        };
        self.config.strategy.choose(&ctx, &mut self.rng)
    }

    /// A question about words `a` and `b`: a rollout of each, sides at random.
    fn question(&mut self, a: usize, b: usize) -> Option<Question> {
        let (ra, rb) = (self.pick_rollout(a)?, self.pick_rollout(b)?);
        let (left, right) = if self.rng.random_bool(0.5) {
            (ra, rb)
        } else {
            (rb, ra)
        };
        *self.shown.entry(left).or_default() += 1;
        *self.shown.entry(right).or_default() += 1;
        let q = Question {
            lease: self.next_lease,
            q: self.next_q,
            left,
            right,
        };
        self.next_lease += 1;
        self.next_q += 1;
        Some(q)
    }

    /// A rollout showing word `w`: one shown least often so far.
    fn pick_rollout(&mut self, w: usize) -> Option<usize> {
        let members = self.members.get(w)?;
        let times = |r: &usize| self.shown.get(r).copied().unwrap_or(0);
        let least = members.iter().map(times).min()?;
        let pool: Vec<usize> = members
            .iter()
            .copied()
            .filter(|r| times(r) == least)
            .collect();
        pool.choose(&mut self.rng).copied()
    }

    /// The index and question of `client`'s open lease `lease`, if it may be answered at `now`
    /// within the budget (an expired lease is dropped).
    fn answerable(
        &mut self,
        client: &str,
        lease: u64,
        now: f64,
    ) -> Result<(usize, Question), SessionError> {
        let (i, l) = self
            .leases
            .iter()
            .enumerate()
            .find(|(_, l)| l.question.lease == lease)
            .ok_or(SessionError::UnknownLease(lease))?;
        if l.client != client {
            return Err(SessionError::NotYours(lease));
        }
        if now - l.issued >= self.config.lease_s {
            self.drop_expired(now);
            return Err(SessionError::Expired {
                lease,
                lease_s: self.config.lease_s,
            });
        }
        if self.used() >= self.config.budget {
            return Err(SessionError::BudgetSpent(self.config.budget));
        }
        Ok((i, l.question.clone()))
    }

    /// Records `client`'s answer to the question of `lease` (a judgment or a can't-tell) at
    /// time `now`; its line is on disk when this returns. Whoever calls this holds the session
    /// (`&mut`), so the checks and the write are one step: at most `budget` answers are ever
    /// in the file, however many clients answer at once.
    ///
    /// # Errors
    /// [`SessionError::UnknownLease`] for a lease not open, [`SessionError::NotYours`] for
    /// another client's, [`SessionError::Expired`] for one older than the lease time (it is
    /// dropped), [`SessionError::BudgetSpent`] once the budget is used, and
    /// [`SessionError::Store`] if the answer could not be made durable (the question stays
    /// open, the file has no trace of it).
    pub fn answer(
        &mut self,
        client: &str,
        lease: u64,
        verdict: Verdict,
        annotator: Option<&str>,
        time_s: Option<f64>,
        now: f64,
    ) -> Result<Status, SessionError> {
        let (i, q) = self.answerable(client, lease, now)?;
        let (Some(wl), Some(wr)) = (self.word_of(q.left), self.word_of(q.right)) else {
            return Err(SessionError::UnknownLease(lease));
        };
        let outcome = match verdict {
            // A can't-tell keeps its two words left first, as a judgment for the left one does.
            Verdict::Left | Verdict::Skip => Outcome {
                winner: wl,
                loser: wr,
                tie: false,
            },
            Verdict::Right => Outcome {
                winner: wr,
                loser: wl,
                tie: false,
            },
            Verdict::Equal => Outcome {
                winner: wl,
                loser: wr,
                tie: true,
            },
        };
        let judged = verdict != Verdict::Skip;
        let id = format!("q{}:r{}-r{}", q.q, q.left, q.right);
        let word = |w: usize| self.words.get(w).cloned().unwrap_or_default();
        let (annotator, time_s) = (
            annotator.map(str::to_owned),
            time_s.filter(|t| t.is_finite() && *t >= 0.0),
        );
        let record = if judged {
            Record::Judgment(JudgmentRecord {
                preferred: word(outcome.winner),
                rejected: word(outcome.loser),
                tie: outcome.tie,
                annotator: annotator.clone(),
                time_s,
                id: Some(id.clone()),
            })
        } else {
            Record::CannotTell(CannotTellRecord {
                cannot_tell: (word(wl), word(wr)),
                annotator: annotator.clone(),
                time_s,
                id: Some(id.clone()),
            })
        };
        self.store.append(&record)?;
        self.leases.remove(i);
        self.live.push(Given {
            outcome,
            judged,
            id,
            annotator,
            time_s,
        });
        if judged {
            self.posterior.update(outcome);
            self.p_best = self.posterior.p_best();
        }
        Ok(self.status())
    }

    /// Withdraws `annotator`'s latest answer, judgment or can't-tell (a retraction line, synced),
    /// and hands its question back to `client` as the next one to show. Returns the id of the
    /// answer withdrawn (`q<k>:r<left>-r<right>`), `None` if the annotator has none.
    ///
    /// # Errors
    /// [`SessionError::Store`] if the retraction could not be made durable.
    pub fn undo(
        &mut self,
        client: &str,
        annotator: Option<&str>,
        now: f64,
    ) -> Result<Option<String>, SessionError> {
        let Some(i) = self
            .live
            .iter()
            .rposition(|g| g.annotator.as_deref() == annotator)
        else {
            return Ok(None);
        };
        let id = self.live.get(i).map(|g| g.id.clone()).unwrap_or_default();
        self.store.append(&Record::Retract(Retraction {
            retract: id.clone(),
        }))?;
        self.live.remove(i);
        self.refit();
        if let Some((_, left, right)) = parse_id(&id) {
            let q = Question {
                lease: self.next_lease,
                q: self.next_q,
                left,
                right,
            };
            self.next_lease += 1;
            self.next_q += 1;
            let first = self
                .leases
                .iter()
                .map(|l| l.order)
                .min()
                .unwrap_or(0)
                .min(0)
                - 1;
            self.leases.push(Lease {
                question: q,
                client: client.to_owned(),
                issued: now,
                order: first,
            });
        }
        Ok(Some(id))
    }
}

/// The rule [`Session::with_gold`] applies to its rate, for callers that check their input
/// before they open an answer file.
///
/// # Errors
/// [`SessionError::GoldRate`] outside (0, 1].
pub fn check_gold_rate(rate: f64) -> Result<(), SessionError> {
    if rate > 0.0 && rate <= 1.0 {
        Ok(())
    } else {
        Err(SessionError::GoldRate(rate))
    }
}

/// Answers questions: a person behind a page or terminal, or a simulated human.
pub trait Answerer {
    /// The annotator name written with each answer.
    fn annotator(&self) -> String;
    /// The answer to "left (rollout id) or right?".
    fn answer(&mut self, left: usize, right: usize) -> Verdict;
}

/// Asks `answerer` until the session stops (one question at a time, so every choice sees
/// every earlier answer); returns the final status.
///
/// # Errors
/// As [`Session::answer`].
pub fn run(session: &mut Session, answerer: &mut dyn Answerer) -> Result<Status, SessionError> {
    let name = answerer.annotator();
    let mut now = 0.0;
    loop {
        now += 1.0;
        let Some(q) = session.questions(&name, now).into_iter().next() else {
            return Ok(session.status());
        };
        let v = answerer.answer(q.left, q.right);
        session.answer(&name, q.lease, v, Some(&name), None, now)?;
    }
}

/// A resumed file that does not fit is the input's; a refused answer is the client's, not the
/// command's, so the run's.
impl tp2p_fault::Classify for SessionError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Store(s) => s.fault(),
            Self::Resume { .. } | Self::GoldRate(_) | Self::NoGoldPairs { .. } => {
                tp2p_fault::Fault::Input
            }
            Self::UnknownLease(_)
            | Self::NotYours(_)
            | Self::Expired { .. }
            | Self::BudgetSpent(_) => tp2p_fault::Fault::Run,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn behaviours(n: usize) -> Vec<Behaviour> {
        (0..n)
            .map(|i| Behaviour {
                id: 10 + i,
                word: vec![format!("e{i}")],
                video: None,
            })
            .collect()
    }

    fn session(n: usize, config: SessionConfig) -> Session {
        let opened = Opened::memory();
        Session::new(&behaviours(n), opened, config).unwrap()
    }

    fn pair(s: &Session, q: &Question) -> (usize, usize) {
        ordered(s.word_of(q.left).unwrap(), s.word_of(q.right).unwrap())
    }

    #[test]
    fn two_tabs_get_different_pairs_until_a_lease_expires() {
        let config = SessionConfig {
            strategy: Strategy::Random,
            prefetch: 1,
            lease_s: 10.0,
            ..SessionConfig::default()
        };
        // Three words, three pairs: three tabs hold all of them at once.
        let mut s = session(3, config);
        let tab_a = s.questions("a", 0.0);
        let tab_b = s.questions("b", 0.0);
        let tab_c = s.questions("c", 0.0);
        let mut pairs: Vec<_> = [&tab_a, &tab_b, &tab_c]
            .iter()
            .map(|q| pair(&s, &q[0]))
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        assert_eq!(pairs.len(), 3);
        // The same tab asking again (a reload) gets its question back; a fourth tab gets
        // nothing while every pair is out.
        assert_eq!(s.questions("a", 1.0), tab_a);
        assert!(s.questions("d", 1.0).is_empty());
        // Answering a lease twice is refused; another tab's lease too.
        let q = &tab_a[0];
        s.answer("a", q.lease, Verdict::Left, Some("ann"), Some(1.0), 2.0)
            .unwrap();
        assert!(matches!(
            s.answer("a", q.lease, Verdict::Left, Some("ann"), None, 2.0),
            Err(SessionError::UnknownLease(_))
        ));
        let theirs = tab_b[0].lease;
        assert!(matches!(
            s.answer("c", theirs, Verdict::Left, None, None, 2.0),
            Err(SessionError::NotYours(l)) if l == theirs
        ));
        // Once the leases have expired they are dropped: the fourth tab gets a pair, and an
        // answer to an expired lease is refused.
        assert!(matches!(
            s.answer("b", theirs, Verdict::Left, None, None, 20.0),
            Err(SessionError::Expired { lease, .. }) if lease == theirs
        ));
        assert_eq!(s.questions("d", 20.0).len(), 1);
        assert!(matches!(
            s.answer("c", tab_c[0].lease, Verdict::Left, None, None, 20.0),
            Err(SessionError::UnknownLease(_))
        ));
        let text = String::from_utf8(s.store().memory_bytes().unwrap().to_vec()).unwrap();
        let id = format!("q{}:r{}-r{}", q.q, q.left, q.right);
        assert!(
            text.contains(&id) && text.contains("\"annotator\":\"ann\""),
            "{text}"
        );
    }

    #[test]
    fn undo_retracts_and_re_asks_the_same_rollouts_and_resume_replays() {
        let config = SessionConfig {
            strategy: Strategy::Infogain,
            prefetch: 1,
            ..SessionConfig::default()
        };
        let mut s = session(4, config);
        let q1 = s.questions("t", 0.0).remove(0);
        s.answer("t", q1.lease, Verdict::Right, Some("ann"), None, 0.0)
            .unwrap();
        let q2 = s.questions("t", 1.0).remove(0);
        s.answer("t", q2.lease, Verdict::Equal, Some("ann"), None, 1.0)
            .unwrap();
        let before = s.posterior().clone();
        assert_eq!(
            s.undo("t", Some("other"), 2.0).unwrap(),
            None,
            "nothing of 'other' to undo"
        );
        let withdrawn = format!("q{}:r{}-r{}", q2.q, q2.left, q2.right);
        assert_eq!(s.undo("t", Some("ann"), 2.0).unwrap(), Some(withdrawn));
        let again = s.questions("t", 2.0).remove(0);
        assert_eq!((again.left, again.right), (q2.left, q2.right));
        assert!(again.q > q2.q);
        assert_eq!(s.status().answered, 1);
        assert_ne!(s.posterior(), &before);
        // Resuming from the written lines gives the same posterior and continues numbering.
        let opened = Opened {
            store: Store::memory(),
            records: written(&s),
            torn: None,
        };
        let mut r = Session::new(&behaviours(4), opened, config).unwrap();
        assert_eq!(r.posterior(), s.posterior());
        assert!(r.questions("t", 0.0)[0].q > again.q - 1);
    }

    /// The records a memory store holds, as a resume would read them.
    fn written(s: &Session) -> Vec<(usize, Record)> {
        let bytes = s.store().memory_bytes().unwrap().to_vec();
        std::str::from_utf8(&bytes)
            .unwrap()
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, crate::store::tests_parse(l)))
            .collect()
    }

    #[test]
    fn cannot_tell_is_written_survives_a_restart_and_can_be_undone() {
        let config = SessionConfig {
            strategy: Strategy::Random,
            prefetch: 1,
            budget: 10,
            ..SessionConfig::default()
        };
        let mut s = session(4, config);
        let q1 = s.questions("t", 0.0).remove(0);
        s.answer("t", q1.lease, Verdict::Left, Some("ann"), Some(1.0), 0.0)
            .unwrap();
        let q2 = s.questions("t", 1.0).remove(0);
        let st = s
            .answer("t", q2.lease, Verdict::Skip, Some("ann"), Some(2.0), 1.0)
            .unwrap();
        assert_eq!((st.answered, st.skipped), (1, 1));
        // The skip is a line of its own, which the dataset reader keeps and does not rank.
        let bytes = s.store().memory_bytes().unwrap().to_vec();
        let d = tp2p_prefs::Dataset::read(
            &bytes[..],
            "a",
            tp2p_prefs::Format::Jsonl,
            &tp2p_prefs::ReadOptions::default(),
        )
        .unwrap();
        let words = |id: usize| s.words()[s.word_of(id).unwrap()].clone();
        assert_eq!(d.judgments().len(), 1);
        let c = &d.cannot_tell()[0];
        assert_eq!(
            (c.left.clone(), c.right.clone()),
            (words(q2.left), words(q2.right))
        );
        assert_eq!(
            c.id.as_deref(),
            Some(format!("q{}:r{}-r{}", q2.q, q2.left, q2.right).as_str())
        );
        // The session's dataset is what the reader makes of the answer file.
        let own = s.dataset("a").unwrap().unwrap();
        assert_eq!(own.judgments(), d.judgments());
        assert_eq!(own.items(), d.items());
        // A restart counts it: the budget is not handed out again.
        let opened = Opened {
            store: Store::memory(),
            records: written(&s),
            torn: None,
        };
        let r = Session::new(&behaviours(4), opened, config).unwrap();
        assert_eq!((r.status().answered, r.status().skipped), (1, 1));
        assert_eq!(r.posterior(), s.posterior());
        // Undo withdraws the skip (the latest answer) and asks the same rollouts again.
        assert!(s.undo("t", Some("ann"), 3.0).unwrap().is_some());
        assert_eq!((s.status().answered, s.status().skipped), (1, 0));
        let again = s.questions("t", 3.0).remove(0);
        assert_eq!((again.left, again.right), (q2.left, q2.right));
    }

    #[test]
    fn auto_stops_when_confident_and_every_strategy_at_the_budget() {
        for strategy in Strategy::ALL {
            let config = SessionConfig {
                strategy,
                budget: 12,
                stop_at: 0.6,
                prefetch: 1,
                ..SessionConfig::default()
            };
            let mut s = session(3, config);
            // Word 0 always wins: the truth is clear early.
            let mut asked = 0;
            while let Some(q) = s.questions("t", f64::from(asked)).into_iter().next() {
                let (wl, wr) = (s.word_of(q.left).unwrap(), s.word_of(q.right).unwrap());
                let v = match (wl, wr) {
                    (0, _) => Verdict::Left,
                    (_, 0) => Verdict::Right,
                    _ => Verdict::Skip,
                };
                s.answer("t", q.lease, v, None, None, f64::from(asked))
                    .unwrap();
                asked += 1;
            }
            let st = s.status();
            if strategy == Strategy::Auto {
                assert_eq!(st.stop, Some(Stop::Confident), "{st:?}");
                assert!(asked < 12 && st.p_best >= 0.6, "{asked} {st:?}");
            } else {
                assert_eq!((asked, st.stop), (12, Some(Stop::Budget)), "{strategy:?}");
            }
            assert_eq!(st.leader, ["e0"], "{strategy:?}");
        }
    }

    /// Gold questions: e0 < e1 < … by hidden return, the gold file gives three neighbours.
    fn gold_session(config: SessionConfig) -> Session {
        let mut builder = DatasetBuilder::new("gold.jsonl");
        let w = |i: usize| vec![format!("e{i}")];
        for (better, worse) in [(5, 4), (3, 2), (1, 0), (9, 8)] {
            builder
                .push(&NewJudgment {
                    preferred: &w(better),
                    rejected: &w(worse),
                    ..NewJudgment::default()
                })
                .unwrap();
        }
        let gold = Gold::from_dataset(&builder.build().unwrap()).unwrap();
        let mut s = session(6, config);
        // e9 and e8 are not candidates: three of the four pairs are asked.
        assert_eq!(s.with_gold(gold, 0.5).unwrap(), 3);
        s
    }

    /// An oracle and a backwards annotator share a session with gold questions mixed in: the
    /// oracle's gold accuracy is 100 %, the backwards one's low, and the gold questions are
    /// a share of each one's questions near the rate.
    #[test]
    fn gold_questions_score_an_oracle_and_a_backwards_annotator() {
        use crate::simulated::{Preset, Simulated, SimulatedHuman, answer_rng};
        let config = SessionConfig {
            strategy: Strategy::Random,
            budget: 200,
            prefetch: 1,
            ..SessionConfig::default()
        };
        let mut s = gold_session(config);
        let returns: Vec<(usize, f64)> = (0..6).map(|i| (10 + i, i as f64)).collect();
        let mut who: Vec<Simulated> = [Preset::Oracle, Preset::Backwards]
            .into_iter()
            .zip(0..)
            .map(|(p, k)| Simulated::new(SimulatedHuman::preset(p), returns.clone(), answer_rng(k)))
            .collect();
        let gold_pairs = [(4, 5), (2, 3), (0, 1)];
        let mut asked_gold = [0usize; 2];
        for t in 0..200u32 {
            let k = (t % 2) as usize;
            let name = who[k].annotator();
            let q = s.questions(&name, f64::from(t)).remove(0);
            if gold_pairs.contains(&pair(&s, &q)) {
                asked_gold[k] += 1;
            }
            let v = who[k].answer(q.left, q.right);
            s.answer(&name, q.lease, v, Some(&name), None, f64::from(t))
                .unwrap();
        }
        let view = s.annotators().unwrap();
        let gold = |name: &str| {
            let a = view
                .iter()
                .find(|a| a.annotator.as_deref() == Some(name))
                .unwrap();
            a.gold.clone().unwrap()
        };
        let (oracle, backwards) = (gold("simulated-oracle"), gold("simulated-backwards"));
        assert_eq!(oracle.accuracy, Some(1.0), "{view:?}");
        assert!(backwards.accuracy.unwrap() < 0.2, "{view:?}");
        // Half of each one's 100 questions are mixed-in gold ones (50 ± 5), and the random
        // strategy hits a gold pair now and then; every answer on a gold pair is scored.
        for (k, g) in [oracle, backwards].iter().enumerate() {
            assert_eq!(g.n, asked_gold[k]);
            assert!((35..=80).contains(&g.n), "{asked_gold:?}");
        }
        // Crowd-BT's η tells the two apart too.
        let eta = |name: &str| {
            let a = view
                .iter()
                .find(|a| a.annotator.as_deref() == Some(name))
                .unwrap();
            a.reliability.unwrap()
        };
        assert!(
            eta("simulated-backwards") < 0.2 && eta("simulated-oracle") > 0.8,
            "{view:?}"
        );
    }

    #[test]
    fn gold_needs_a_rate_in_range_and_a_pair_of_candidates() {
        let mut s = session(3, SessionConfig::default());
        let only_strangers = {
            let mut b = DatasetBuilder::new("g.jsonl");
            let (x, y) = (vec!["x".to_owned()], vec!["y".to_owned()]);
            b.push(&NewJudgment {
                preferred: &x,
                rejected: &y,
                ..NewJudgment::default()
            })
            .unwrap();
            Gold::from_dataset(&b.build().unwrap()).unwrap()
        };
        assert!(matches!(
            s.with_gold(only_strangers.clone(), 0.0),
            Err(SessionError::GoldRate(_))
        ));
        let e = s.with_gold(only_strangers, 0.1).unwrap_err();
        assert_eq!(
            e.to_string(),
            "g.jsonl: none of its 1 gold pair(s) compares two words of these rollouts (gold \
             questions are asked about the session's own behaviours)"
        );
    }

    #[test]
    fn the_budget_bounds_the_answers_whatever_the_clients_and_expiries() {
        let config = SessionConfig {
            strategy: Strategy::Random,
            budget: 3,
            lease_s: 1.0,
            prefetch: 2,
            ..SessionConfig::default()
        };
        let mut s = session(5, config);
        // Three clients take leases, let them expire, take more, then answer every lease they
        // ever got (the expired ones too), twice over.
        let mut held: Vec<(String, u64)> = Vec::new();
        for now in [0.0, 2.0] {
            for c in ["a", "b", "c"] {
                held.extend(
                    s.questions(c, now)
                        .into_iter()
                        .map(|q| (c.to_owned(), q.lease)),
                );
            }
        }
        for now in [2.5, 2.6] {
            for (c, lease) in &held {
                let _ = s.answer(c, *lease, Verdict::Left, None, None, now);
            }
        }
        assert!(held.len() > 3, "leases were handed out again after expiry");
        assert_eq!(s.status().answered, 3);
        assert_eq!(
            s.store()
                .memory_bytes()
                .unwrap()
                .split(|&b| b == b'\n')
                .count()
                - 1,
            3
        );
        // Undo frees one: the budget allows one more answer, and no more.
        assert!(s.undo("a", None, 10.0).unwrap().is_some());
        let q = s.questions("a", 10.0).remove(0);
        s.answer("a", q.lease, Verdict::Right, None, None, 10.1)
            .unwrap();
        assert!(s.questions("b", 10.2).is_empty());
        assert_eq!(s.status().answered, 3);
    }
}
