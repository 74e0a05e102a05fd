//! `tp2p label --tty`: the labelling page in a terminal (for a robot reached over SSH): both rollouts
//! side by side as text grids on one clock, the words under them, answers by key. The session
//! and the answer file are the same as the page's.

use std::io::{Write, stdout};
use std::time::{Duration, Instant};

use crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use crossterm::terminal::{self, ClearType};
use crossterm::{cursor, execute, queue, style};
use tp2p_label::rollouts::RolloutSet;
use tp2p_label::{Question, Session, Status, Stop, Verdict};
use tp2p_warehouse::record::{Rollout, View};
use tp2p_warehouse::{Dir, DoorState, Place, Pos};

/// The grid of `view` as text, one string per row: `#` wall, `L`/`D`/`/` locked, closed and
/// open door, `k` key, `b` box, `>v<^` the agent.
pub(crate) fn grid(r: &Rollout, view: &View) -> Vec<String> {
    let (c, l) = (r.env.config(), r.env.layout());
    let split = r.env.split();
    let on = |p: &Place, x: u8, y: u8| matches!(p, Place::Floor(q) if *q == Pos::new(x, y));
    (0..c.height)
        .map(|y| {
            (0..c.width)
                .map(|x| {
                    if view.agent == Pos::new(x, y) {
                        match view.dir {
                            Dir::Right => '>',
                            Dir::Down => 'v',
                            Dir::Left => '<',
                            Dir::Up => '^',
                        }
                    } else if on(&view.key, x, y) {
                        'k'
                    } else if on(&view.box_place, x, y) {
                        'b'
                    } else if x == split && y == l.door_y {
                        match view.door {
                            DoorState::Locked => 'L',
                            DoorState::Closed => 'D',
                            DoorState::Open => '/',
                        }
                    } else if x == 0
                        || y == 0
                        || x + 1 == c.width
                        || y + 1 == c.height
                        || x == split
                    {
                        '#'
                    } else {
                        '.'
                    }
                })
                .collect()
        })
        .collect()
}

/// What one side shows at step `t`: the grid, what is carried, then the word with the events
/// so far marked.
pub(crate) fn side(r: &Rollout, t: usize) -> Vec<String> {
    let Some(f) = r.frames.get(t.min(r.frames.len().saturating_sub(1))) else {
        return Vec::new();
    };
    let mut out = grid(r, &f.state);
    let mut carried = Vec::new();
    if f.state.key == Place::Carried {
        carried.push("key");
    }
    if f.state.box_place == Place::Carried {
        carried.push("box");
    }
    out.push(if carried.is_empty() {
        String::new()
    } else {
        format!("carrying {}", carried.join(", "))
    });
    out.extend(word_lines(
        r.events.iter().map(|e| (e.t, e.event.as_str())),
        t,
    ));
    out
}

/// The word with the events up to step `t` marked.
fn word_lines<'a>(events: impl Iterator<Item = (usize, &'a str)>, t: usize) -> Vec<String> {
    let out: Vec<String> = events
        .enumerate()
        .map(|(i, (at, name))| {
            let mark = if at <= t { '*' } else { ' ' };
            format!("{mark}{}. {name}", i + 1)
        })
        .collect();
    if out.is_empty() {
        vec!["(no events)".to_owned()]
    } else {
        out
    }
}

/// What rollout `id` shows at step `t`: the warehouse's grid, or (any other environment: a
/// terminal plays no video) the step and the word.
fn side_of(set: &RolloutSet, id: usize, t: usize) -> Vec<String> {
    if let Some(w) = set.warehouse(id) {
        return side(w, t);
    }
    let Some(r) = set.get(id) else {
        return Vec::new();
    };
    let mut out = vec![format!("step {}", t.min(last_step(set, id)))];
    if r.video.is_some() || r.frames.is_some() {
        out.push("(its video plays on the page)".to_owned());
    }
    out.extend(word_lines(
        r.events.iter().map(|e| (e.t, e.event.as_str())),
        t,
    ));
    out
}

/// The last step of rollout `id` the clock runs to.
fn last_step(set: &RolloutSet, id: usize) -> usize {
    if let Some(w) = set.warehouse(id) {
        return w.frames.len().saturating_sub(1);
    }
    set.get(id).map_or(0, |r| {
        r.steps
            .unwrap_or_else(|| r.events.last().map_or(0, |e| e.t))
    })
}

struct Clock {
    t: usize,
    playing: bool,
    speed: f64,
    last: Instant,
}

fn header(s: &Status, q: Option<&Question>) -> String {
    let leader = if s.leader.is_empty() {
        "(empty)".to_owned()
    } else {
        s.leader.join(" ")
    };
    let k = s.answered + s.skipped + usize::from(q.is_some());
    format!(
        "question {k} of {} | sigma_max candidate: {leader} | P(best) {:.2}",
        s.budget, s.p_best
    )
}

/// The two sides next to each other, with the clock line.
fn pair_lines(question: &Question, set: &RolloutSet, clock: &Clock) -> Vec<String> {
    let (lhs, rhs) = (
        side_of(set, question.left, clock.t),
        side_of(set, question.right, clock.t),
    );
    let title = format!("LEFT  q{}:r{}", question.q, question.left);
    let mut lines = vec![format!("{title:<28}RIGHT r{}", question.right)];
    for row in 0..lhs.len().max(rhs.len()) {
        let cell_l = lhs.get(row).map_or("", String::as_str);
        let cell_r = rhs.get(row).map_or("", String::as_str);
        lines.push(format!("{cell_l:<28}{cell_r}"));
    }
    let state = if clock.playing { "playing" } else { "paused" };
    lines.push(String::new());
    lines.push(format!("t = {} ({state}, {}x)", clock.t, clock.speed));
    lines
}

fn draw(
    out: &mut impl Write,
    status: &Status,
    question: Option<&Question>,
    set: &RolloutSet,
    clock: &Clock,
    note: &str,
) -> std::io::Result<()> {
    queue!(out, cursor::MoveTo(0, 0), terminal::Clear(ClearType::All))?;
    let mut lines = vec![header(status, question), String::new()];
    match (question, status.stop) {
        (Some(q), _) => lines.extend(pair_lines(q, set, clock)),
        (None, Some(Stop::Confident)) => {
            lines.push("Stop rule met: P(best) reached the threshold. q to quit.".to_owned());
        }
        (None, _) => lines.push("Budget spent. q to quit.".to_owned()),
    }
    lines.push(String::new());
    lines.push("<- left better  -> right better  down equal  s can't tell  u undo  space play/pause  . step  r replay  +/- speed  q quit".to_owned());
    lines.push(note.to_owned());
    for (i, line) in lines.iter().enumerate() {
        queue!(
            out,
            cursor::MoveTo(0, u16::try_from(i).unwrap_or(u16::MAX)),
            style::Print(line)
        )?;
    }
    out.flush()
}

enum Key {
    Verdict(Verdict),
    Undo,
    Quit,
    Other,
}

fn key(k: KeyEvent, clock: &mut Clock) -> Key {
    match k.code {
        KeyCode::Left => Key::Verdict(Verdict::Left),
        KeyCode::Right => Key::Verdict(Verdict::Right),
        KeyCode::Down => Key::Verdict(Verdict::Equal),
        KeyCode::Char('s') => Key::Verdict(Verdict::Skip),
        KeyCode::Char('u') | KeyCode::Backspace => Key::Undo,
        KeyCode::Char('q') | KeyCode::Esc => Key::Quit,
        KeyCode::Char('c') if k.modifiers.contains(KeyModifiers::CONTROL) => Key::Quit,
        KeyCode::Char(' ') => {
            clock.playing = !clock.playing;
            Key::Other
        }
        KeyCode::Char('.') => {
            clock.playing = false;
            clock.t += 1;
            Key::Other
        }
        KeyCode::Char('r') => {
            (clock.t, clock.playing) = (0, true);
            Key::Other
        }
        KeyCode::Char('+') => {
            clock.speed = (clock.speed * 2.0).min(8.0);
            Key::Other
        }
        KeyCode::Char('-') => {
            clock.speed = (clock.speed / 2.0).max(0.25);
            Key::Other
        }
        _ => Key::Other,
    }
}

/// Runs the terminal session until the person quits; returns the final status.
pub(crate) fn run(
    session: &mut Session,
    set: &RolloutSet,
    annotator: &str,
) -> anyhow::Result<Status> {
    terminal::enable_raw_mode()?;
    let mut out = stdout();
    execute!(out, terminal::EnterAlternateScreen, cursor::Hide)?;
    let result = main_loop(session, set, annotator, &mut out);
    execute!(out, cursor::Show, terminal::LeaveAlternateScreen)?;
    terminal::disable_raw_mode()?;
    result
}

fn main_loop(
    session: &mut Session,
    set: &RolloutSet,
    annotator: &str,
    out: &mut impl Write,
) -> anyhow::Result<Status> {
    let start = Instant::now();
    let mut clock = Clock {
        t: 0,
        playing: true,
        speed: 1.0,
        last: Instant::now(),
    };
    let mut note = "";
    let mut current: Option<(Question, Instant)> = None;
    loop {
        if current.is_none() {
            current = session
                .questions("tty", start.elapsed().as_secs_f64())
                .into_iter()
                .next()
                .map(|q| (q, Instant::now()));
            clock.t = 0;
            clock.playing = true;
        }
        let q = current.as_ref().map(|(q, _)| q);
        draw(out, &session.status(), q, set, &clock, note)?;
        let longest = q.map_or(0, |q| last_step(set, q.left).max(last_step(set, q.right)));
        let step = Duration::from_secs_f64(0.25 / clock.speed);
        if event::poll(step.saturating_sub(clock.last.elapsed()))? {
            let Event::Key(k) = event::read()? else {
                continue;
            };
            if k.kind != KeyEventKind::Press {
                continue;
            }
            match key(k, &mut clock) {
                Key::Quit => return Ok(session.status()),
                Key::Undo => {
                    let now = start.elapsed().as_secs_f64();
                    note = if session.undo("tty", Some(annotator), now)?.is_some() {
                        "last answer withdrawn"
                    } else {
                        "nothing to undo"
                    };
                    // The retracted question comes back first.
                    current = None;
                }
                Key::Verdict(v) => {
                    if let Some((q, shown)) = current.take() {
                        session.answer(
                            "tty",
                            q.lease,
                            v,
                            Some(annotator),
                            Some(shown.elapsed().as_secs_f64()),
                            start.elapsed().as_secs_f64(),
                        )?;
                        note = if v == Verdict::Skip {
                            "skipped"
                        } else {
                            "answer saved"
                        };
                    }
                }
                Key::Other => {}
            }
        } else if clock.playing {
            clock.last = Instant::now();
            if clock.t < longest {
                clock.t += 1;
            } else {
                clock.playing = false;
            }
        }
        clock.t = clock.t.min(longest);
    }
}
