//! The JSON Lines reader: one judgment object per line, parsed in place with serde visitors
//! that record *which* rule was broken, so errors carry `serde_json`'s column and our wording.

mod fast;

use std::borrow::Cow;
use std::cell::Cell;
use std::fmt;
use std::io::BufRead;

use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};

use super::intern::Interner;
use super::record::{Retraction, SECONDS};
use super::{
    Builder, CannotTell, CannotTellRecord, DatasetError, Field as Key, Judgment, Problem,
    char_column, check_event, self_comparison_of, utf8,
};

/// The problem a visitor found; `serde_json`'s error only carries a message and a position, so
/// the kind travels beside it.
type Slot = Cell<Option<Problem>>;

fn fail<E: de::Error>(slot: &Slot, problem: Problem) -> E {
    let msg = problem.to_string();
    slot.set(Some(problem));
    E::custom(msg)
}

/// Files from this size on are parsed on two threads (below it a thread costs more than it
/// saves: 1 MiB is about 8 ms of parsing).
const PARALLEL_BYTES: usize = 1 << 20;

/// Reads JSON Lines from `reader` into `b`.
pub(super) fn read(mut reader: impl BufRead, b: &mut Builder) -> Result<(), DatasetError> {
    let mut text = Vec::new();
    reader.read_to_end(&mut text).map_err(|e| b.io(e))?;
    let parts = if text.len() >= PARALLEL_BYTES { 2 } else { 1 };
    read_parts(&text, parts, b)
}

/// Parses `text` in `parts` runs of whole lines, each on its own thread, then hands the runs'
/// judgments, retractions and rejections to `b` in file order, so the result (item numbers,
/// the first error, the skipped lines) is the same as one thread's.
fn read_parts(text: &[u8], parts: usize, b: &mut Builder) -> Result<(), DatasetError> {
    let stop_at_error = !b.skip_invalid;
    let runs = split_lines(text, parts);
    let chunks: Vec<Chunk> = std::thread::scope(|scope| {
        let others: Vec<_> = runs
            .iter()
            .skip(1)
            .map(|&run| scope.spawn(move || Chunk::parse(run, false, stop_at_error)))
            .collect();
        let first = Chunk::parse(
            runs.first().copied().unwrap_or_default(),
            true,
            stop_at_error,
        );
        std::iter::once(first)
            .chain(
                others
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))),
            )
            .collect()
    });
    let mut offset = 0;
    for chunk in chunks {
        let lines = chunk.lines;
        chunk.apply(b, offset)?;
        offset += lines;
    }
    Ok(())
}

/// `text` cut into at most `parts` runs of whole lines (each cut just after a `\n`).
fn split_lines(text: &[u8], parts: usize) -> Vec<&[u8]> {
    let mut runs = Vec::with_capacity(parts);
    let mut rest = text;
    for k in (1..parts.max(1)).rev() {
        let target = rest.len() / (k + 1);
        let Some(nl) = rest
            .get(target..)
            .and_then(|t| t.iter().position(|&c| c == b'\n'))
        else {
            break;
        };
        let (head, tail) = rest.split_at(target + nl + 1);
        runs.push(head);
        rest = tail;
    }
    runs.push(rest);
    runs
}

/// Lines in `body` (a run without its final `\n`), to size the judgment vector once.
#[allow(clippy::naive_bytecount)] // auto-vectorised: 0.3 ms for 4 MB, not worth a crate
fn line_count(body: &[u8]) -> usize {
    body.iter().filter(|&&c| c == b'\n').count() + 1
}

/// A line of a run that is not a judgment; line numbers count from the run's start.
enum Event {
    Retract {
        line: usize,
        id: String,
    },
    CannotTell(CannotTell),
    Reject {
        line: usize,
        column: usize,
        problem: Problem,
    },
}

/// One run of lines, parsed: its judgments (line numbers from the run's start, item numbers
/// the run's own) and its other lines, each after the judgments before it.
struct Chunk {
    lines: usize,
    interner: Interner,
    judgments: Vec<Judgment>,
    /// `(judgments before it, event)`.
    events: Vec<(usize, Event)>,
    /// The event ids of the line being parsed (its words are ranges of it).
    ids: Vec<u32>,
}

impl Chunk {
    /// Parses the run `text`; `first` if it starts the file (where a byte-order mark may be).
    /// With `stop_at_error` it stops at its first rejected line, the only one to be reported.
    fn parse(text: &[u8], first: bool, stop_at_error: bool) -> Self {
        let body = text.strip_suffix(b"\n").unwrap_or(text);
        let mut chunk = Self {
            lines: 0,
            interner: Interner::default(),
            judgments: Vec::with_capacity(line_count(body)),
            events: Vec::new(),
            ids: Vec::new(),
        };
        if text.is_empty() {
            return chunk;
        }
        let slot = Slot::new(None);
        for bytes in body.split(|&c| c == b'\n') {
            chunk.lines += 1;
            let bom = first && chunk.lines == 1;
            if !chunk.line(bytes, bom, &slot) && stop_at_error {
                break;
            }
        }
        chunk
    }

    /// Parses line `self.lines`; false if it was rejected.
    fn line(&mut self, mut bytes: &[u8], bom_allowed: bool, slot: &Slot) -> bool {
        let line_no = self.lines;
        if let Some(rest) = bytes.strip_suffix(b"\r") {
            bytes = rest;
        }
        let mut bom = 0;
        if bom_allowed && let Some(rest) = bytes.strip_prefix("\u{feff}".as_bytes()) {
            bytes = rest;
            bom = 1;
        }
        let line = match utf8(bytes) {
            Ok(s) => s,
            Err(column) => return self.reject(line_no, column + bom, Problem::NotUtf8),
        };
        if line.trim().is_empty() {
            return true;
        }
        self.ids.clear();
        if let Some(raw) = fast::parse(line, &mut self.interner, &mut self.ids) {
            return self.judgment(line_no, raw);
        }
        match parse_line(line, slot, &mut self.interner, &mut self.ids) {
            Ok(raw) => self.judgment(line_no, raw),
            Err(_) if let Some(id) = retraction(line) => {
                // Tried second: a judgment line never pays for it.
                self.events
                    .push((self.judgments.len(), Event::Retract { line: line_no, id }));
                true
            }
            Err(e) => {
                let problem = slot.take().unwrap_or_else(|| Problem::Json {
                    message: strip_position(&e.to_string()),
                });
                if matches!(&problem, Problem::UnknownField { field } if field == "cannot_tell") {
                    return self.cannot_tell(line_no, line);
                }
                let column = token_start(line, e.column(), &problem);
                self.reject(line_no, char_column(line, column) + bom, problem)
            }
        }
    }

    fn judgment(&mut self, line: usize, raw: Raw<'_>) -> bool {
        let ids = |r: std::ops::Range<usize>| self.ids.get(r).unwrap_or_default();
        let (pref, rej) = (ids(raw.preferred), ids(raw.rejected));
        // Same event ids, same names: the rule of `self_comparison`, without the strings.
        if pref == rej {
            let problem = self_comparison_of(pref.iter().map(|&id| self.interner.name(id)));
            return self.reject(line, 1, problem);
        }
        let preferred = self.interner.word_of(pref);
        let rejected = self.interner.word_of(rej);
        self.judgments.push(Judgment {
            line,
            preferred,
            rejected,
            tie: raw.tie,
            annotator: raw.annotator.map(Cow::into_owned),
            time_s: raw.time_s,
            id: raw.id,
        });
        true
    }

    /// A line whose first unknown field is `cannot_tell`: a can't-tell record, or malformed.
    fn cannot_tell(&mut self, line_no: usize, line: &str) -> bool {
        match cannot_tell(line) {
            Ok(mut c) => {
                c.line = line_no;
                self.events
                    .push((self.judgments.len(), Event::CannotTell(c)));
                true
            }
            Err(message) => self.reject(line_no, 1, Problem::CannotTell { message }),
        }
    }

    fn reject(&mut self, line: usize, column: usize, problem: Problem) -> bool {
        let event = Event::Reject {
            line,
            column,
            problem,
        };
        self.events.push((self.judgments.len(), event));
        false
    }

    /// Hands the run, whose first line is line `offset + 1` of the file, to `b`. The run's items
    /// are renumbered into `b`'s on first use, which keeps numbering by first appearance.
    fn apply(self, b: &mut Builder, offset: usize) -> Result<(), DatasetError> {
        let Self {
            interner,
            mut judgments,
            events,
            ..
        } = self;
        if b.interner.is_empty() {
            // No items yet (the file's first run): its numbering is already the file's.
            b.interner = interner;
        } else {
            let mut memo = Vec::new();
            for j in &mut judgments {
                j.preferred = b.interner.absorb(&interner, j.preferred, &mut memo);
                j.rejected = b.interner.absorb(&interner, j.rejected, &mut memo);
            }
        }
        for j in &mut judgments {
            j.line += offset;
        }
        if b.judgments.is_empty() && events.is_empty() {
            // The common case, taken without copying.
            b.judgments = judgments;
            return Ok(());
        }
        let mut rest = judgments.into_iter();
        let mut taken = 0;
        for (before, event) in events {
            b.judgments.extend(rest.by_ref().take(before - taken));
            taken = before;
            match event {
                Event::Retract { line, id } => b.retract(line + offset, id)?,
                Event::CannotTell(mut c) => {
                    c.line += offset;
                    b.cannot_tell.push(c);
                }
                Event::Reject {
                    line,
                    column,
                    problem,
                } => b.reject(line + offset, column, problem)?,
            }
        }
        b.judgments.extend(rest);
        Ok(())
    }
}

/// A can't-tell record ([`CannotTellRecord`]), checked by its rules
/// ([`CannotTellRecord::check`]); its line is 0.
fn cannot_tell(line: &str) -> Result<CannotTell, String> {
    let r: CannotTellRecord =
        serde_json::from_str(line).map_err(|e| strip_position(&e.to_string()))?;
    r.check().map_err(|p| cannot_tell_problem(&p))?;
    let (left, right) = r.cannot_tell;
    Ok(CannotTell {
        line: 0,
        left,
        right,
        annotator: r.annotator,
        time_s: r.time_s,
        id: r.id,
    })
}

/// The message of a can't-tell's problem, as the reader has always worded it.
fn cannot_tell_problem(p: &Problem) -> String {
    match p {
        Problem::WrongValue {
            field: "time_s", ..
        } => format!("time_s must be {SECONDS}"),
        other => other.to_string(),
    }
}

/// The id of a retraction record ([`Retraction`]: an undo, see the module docs of
/// [`super`]), or `None` if the line is not one.
fn retraction(line: &str) -> Option<String> {
    if !line.contains("\"retract\"") {
        return None;
    }
    serde_json::from_str::<Retraction>(line)
        .ok()
        .map(|r| r.retract)
}

/// Parses one judgment line; its event names are interned into `interner` as they are read,
/// their ids appended to `ids` (the words are ranges of it).
fn parse_line<'a>(
    line: &'a str,
    slot: &Slot,
    interner: &mut Interner,
    ids: &mut Vec<u32>,
) -> Result<Raw<'a>, serde_json::Error> {
    slot.set(None);
    let mut de = serde_json::Deserializer::from_str(line);
    let raw = JudgmentSeed {
        slot,
        interner,
        ids,
    }
    .deserialize(&mut de)?;
    de.end()?;
    Ok(raw)
}

/// `serde_json` reports the end of the offending token; for problems about a string token (a
/// field name or an event name) whose JSON text ends there, point at its opening quote instead.
fn token_start(line: &str, byte_col: usize, problem: &Problem) -> usize {
    let token = match problem {
        Problem::UnknownField { field } => field.as_str(),
        Problem::DuplicateField { field } => field,
        Problem::WhitespaceInEvent { event, .. } => event.as_str(),
        Problem::EmptyEvent { .. } => "",
        _ => return byte_col,
    };
    let Ok(json) = serde_json::to_string(token) else {
        return byte_col;
    };
    match line.get(..byte_col) {
        Some(head) if head.ends_with(&json) => byte_col + 1 - json.len(),
        _ => byte_col,
    }
}

/// `serde_json`'s Display appends " at line L column C"; we print our own position.
fn strip_position(msg: &str) -> String {
    match msg.rfind(" at line ") {
        Some(i) => msg.get(..i).unwrap_or(msg).to_string(),
        None => msg.to_string(),
    }
}

/// One judgment line: its words as ranges of the line's event ids, its annotator borrowed from
/// the line when it has no escapes.
#[derive(Default)]
struct Raw<'a> {
    preferred: std::ops::Range<usize>,
    rejected: std::ops::Range<usize>,
    tie: bool,
    annotator: Option<Cow<'a, str>>,
    time_s: Option<f64>,
    id: Option<String>,
}

/// Visitor methods that reject a JSON type, naming what was found.
macro_rules! reject {
    ($de:lifetime; bool) => {
        fn visit_bool<E: de::Error>(self, _: bool) -> Result<Self::Value, E> {
            Err(self.wrong("a boolean"))
        }
    };
    ($de:lifetime; num) => {
        fn visit_i64<E: de::Error>(self, _: i64) -> Result<Self::Value, E> {
            Err(self.wrong("a number"))
        }
        fn visit_u64<E: de::Error>(self, _: u64) -> Result<Self::Value, E> {
            Err(self.wrong("a number"))
        }
        fn visit_f64<E: de::Error>(self, _: f64) -> Result<Self::Value, E> {
            Err(self.wrong("a number"))
        }
    };
    ($de:lifetime; float) => {
        fn visit_f64<E: de::Error>(self, _: f64) -> Result<Self::Value, E> {
            Err(self.wrong("a number with a fraction or exponent"))
        }
    };
    ($de:lifetime; str) => {
        fn visit_str<E: de::Error>(self, _: &str) -> Result<Self::Value, E> {
            Err(self.wrong("a string"))
        }
    };
    ($de:lifetime; null) => {
        fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
            Err(self.wrong("null"))
        }
    };
    ($de:lifetime; seq) => {
        fn visit_seq<A: SeqAccess<$de>>(self, _: A) -> Result<Self::Value, A::Error> {
            Err(self.wrong("an array"))
        }
    };
    ($de:lifetime; map) => {
        fn visit_map<A: MapAccess<$de>>(self, _: A) -> Result<Self::Value, A::Error> {
            Err(self.wrong("an object"))
        }
    };
    ($de:lifetime; $($kind:ident),+) => {
        $(reject!($de; $kind);)+
    };
}

/// A field visitor: knows its field and what it expects, for messages.
#[derive(Clone, Copy)]
struct Field<'s> {
    slot: &'s Slot,
    field: &'static str,
}

impl Field<'_> {
    fn wrong_value<E: de::Error>(self, expected: &'static str, found: impl Into<String>) -> E {
        fail(
            self.slot,
            Problem::WrongValue {
                field: self.field,
                expected,
                found: found.into(),
            },
        )
    }
}

// ---------------------------------------------------------------- the judgment object

struct JudgmentSeed<'s> {
    slot: &'s Slot,
    interner: &'s mut Interner,
    ids: &'s mut Vec<u32>,
}

impl<'de> DeserializeSeed<'de> for JudgmentSeed<'_> {
    type Value = Raw<'de>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Raw<'de>, D::Error> {
        d.deserialize_any(self)
    }
}

impl JudgmentSeed<'_> {
    fn wrong<E: de::Error>(&self, found: &str) -> E {
        fail(
            self.slot,
            Problem::NotObject {
                found: found.to_string(),
            },
        )
    }
}

impl<'de> Visitor<'de> for JudgmentSeed<'_> {
    type Value = Raw<'de>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a judgment object")
    }

    reject!('de; bool, num, str, null, seq);

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Raw<'de>, A::Error> {
        let Self {
            slot,
            interner,
            ids,
        } = self;
        let mut seen = [false; 6];
        let mut preferred = None;
        let mut rejected = None;
        let mut raw = Raw::default();
        while let Some(key) = map.next_key_seed(KeySeed { slot })? {
            let seen_before = seen
                .get_mut(key as usize)
                .map(|s| std::mem::replace(s, true));
            if seen_before == Some(true) {
                return Err(fail(slot, Problem::DuplicateField { field: key.name() }));
            }
            let field = Field {
                slot,
                field: key.name(),
            };
            match key {
                Key::Preferred | Key::Rejected => {
                    let events = Events {
                        field,
                        interner: &mut *interner,
                        ids: &mut *ids,
                    };
                    let range = Some(map.next_value_seed(events)?);
                    if key == Key::Preferred {
                        preferred = range;
                    } else {
                        rejected = range;
                    }
                }
                Key::Tie => raw.tie = map.next_value_seed(Tie(field))?,
                Key::Annotator => raw.annotator = map.next_value_seed(Annotator(field))?,
                Key::TimeS => raw.time_s = map.next_value_seed(TimeS(field))?,
                Key::Id => raw.id = map.next_value_seed(Id(field))?,
            }
        }
        let Some(preferred) = preferred else {
            return Err(fail(slot, Problem::MissingField { field: "preferred" }));
        };
        let Some(rejected) = rejected else {
            return Err(fail(slot, Problem::MissingField { field: "rejected" }));
        };
        raw.preferred = preferred;
        raw.rejected = rejected;
        Ok(raw)
    }
}

struct KeySeed<'s> {
    slot: &'s Slot,
}

impl<'de> DeserializeSeed<'de> for KeySeed<'_> {
    type Value = Key;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Key, D::Error> {
        d.deserialize_str(self)
    }
}

impl Visitor<'_> for KeySeed<'_> {
    type Value = Key;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a field name")
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Key, E> {
        Key::from_name(s).ok_or_else(|| {
            fail(
                self.slot,
                Problem::UnknownField {
                    field: s.to_string(),
                },
            )
        })
    }
}

// ---------------------------------------------------------------- events

struct Events<'s> {
    field: Field<'s>,
    interner: &'s mut Interner,
    ids: &'s mut Vec<u32>,
}

impl<'de> DeserializeSeed<'de> for Events<'_> {
    type Value = std::ops::Range<usize>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl Events<'_> {
    fn wrong<E: de::Error>(&self, found: &str) -> E {
        self.field.wrong_value("a JSON array of event names", found)
    }
}

impl<'de> Visitor<'de> for Events<'_> {
    type Value = std::ops::Range<usize>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an array of event names")
    }

    reject!('de; bool, num, str, null, map);

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let start = self.ids.len();
        while let Some(id) = seq.next_element_seed(EventName {
            field: self.field,
            interner: &mut *self.interner,
        })? {
            self.ids.push(id);
        }
        Ok(start..self.ids.len())
    }
}

/// One event name, checked and interned.
struct EventName<'s> {
    field: Field<'s>,
    interner: &'s mut Interner,
}

impl<'de> DeserializeSeed<'de> for EventName<'_> {
    type Value = u32;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl EventName<'_> {
    fn wrong<E: de::Error>(&self, found: &str) -> E {
        self.field.wrong_value("an event name (a string)", found)
    }
}

impl<'de> Visitor<'de> for EventName<'_> {
    type Value = u32;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an event name")
    }

    reject!('de; bool, num, null, seq, map);

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
        check_event(self.field.field, s).map_err(|p| fail(self.field.slot, p))?;
        Ok(self.interner.event(s))
    }
}

// ---------------------------------------------------------------- optional fields

struct Tie<'s>(Field<'s>);

impl<'de> DeserializeSeed<'de> for Tie<'_> {
    type Value = bool;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<bool, D::Error> {
        d.deserialize_any(self)
    }
}

impl Tie<'_> {
    fn wrong<E: de::Error>(&self, found: &str) -> E {
        self.0.wrong_value("true or false", found)
    }
}

impl<'de> Visitor<'de> for Tie<'_> {
    type Value = bool;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("true or false")
    }

    reject!('de; num, str, seq, map);

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<bool, E> {
        Ok(v)
    }

    fn visit_unit<E: de::Error>(self) -> Result<bool, E> {
        Ok(false)
    }
}

struct Annotator<'s>(Field<'s>);

impl<'de> DeserializeSeed<'de> for Annotator<'_> {
    type Value = Option<Cow<'de, str>>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl Annotator<'_> {
    fn wrong<E: de::Error>(&self, found: &str) -> E {
        self.0.wrong_value("a string", found)
    }
}

impl<'de> Visitor<'de> for Annotator<'_> {
    type Value = Option<Cow<'de, str>>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a string")
    }

    reject!('de; bool, num, seq, map);

    fn visit_borrowed_str<E: de::Error>(self, s: &'de str) -> Result<Self::Value, E> {
        Ok(Some(Cow::Borrowed(s)))
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
        Ok(Some(Cow::Owned(s.to_string())))
    }

    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }
}

struct TimeS<'s>(Field<'s>);

impl<'de> DeserializeSeed<'de> for TimeS<'_> {
    type Value = Option<f64>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl TimeS<'_> {
    fn wrong<E: de::Error>(&self, found: &str) -> E {
        self.0.wrong_value(SECONDS, found)
    }
}

impl<'de> Visitor<'de> for TimeS<'_> {
    type Value = Option<f64>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(SECONDS)
    }

    reject!('de; bool, str, seq, map);

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        Ok(Some(v as f64))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        if v < 0 {
            return Err(self.0.wrong_value(SECONDS, v.to_string()));
        }
        Ok(Some(v as f64))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        // serde_json never yields NaN or infinities; `-0.0` is accepted as 0.
        if v < 0.0 || !v.is_finite() {
            return Err(self.0.wrong_value(SECONDS, v.to_string()));
        }
        Ok(Some(v))
    }

    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }
}

struct Id<'s>(Field<'s>);

impl<'de> DeserializeSeed<'de> for Id<'_> {
    type Value = Option<String>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl Id<'_> {
    fn wrong<E: de::Error>(&self, found: &str) -> E {
        self.0.wrong_value("a string or an integer", found)
    }
}

impl<'de> Visitor<'de> for Id<'_> {
    type Value = Option<String>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a string or an integer")
    }

    reject!('de; bool, float, seq, map);

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
        Ok(Some(s.to_string()))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        Ok(Some(v.to_string()))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        Ok(Some(v.to_string()))
    }

    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Format;

    /// Lines of every kind a run can meet: judgments (new and repeated words, ties, ids),
    /// retractions (known and unknown), blank and CRLF lines, bad JSON, self-comparisons.
    fn line(k: u64) -> String {
        let a = k % 7;
        let b = (k / 7) % 5;
        match k % 13 {
            0 => format!("{{\"retract\": \"q{}\"}}", k.saturating_sub(13)),
            11 => format!("{{\"cannot_tell\": [[\"e{a}\"], []], \"id\": \"q{k}\"}}"),
            12 => "{\"cannot_tell\": [[\"e\"]]}".to_owned(),
            1 => String::new(),
            2 => format!("{{\"preferred\": [\"e{a}\"], \"rejected\": [\"e{a}\"]}}"),
            3 => "{\"preferred\": [\"x\"]".to_owned(),
            4 => format!(
                "{{\"preferred\": [\"e{a}\", \"f{b}\"], \"rejected\": [], \"tie\": true}}\r"
            ),
            5 => "{\"retract\": \"nobody\"}".to_owned(),
            _ => format!(
                "{{\"preferred\": [\"e{a}\"], \"rejected\": [\"f{b}\", \"e{a}\"], \"id\": \"q{k}\"}}"
            ),
        }
    }

    fn read_with(
        text: &str,
        parts: usize,
        skip_invalid: bool,
    ) -> Result<crate::Dataset, DatasetError> {
        let mut b = Builder::new("t.jsonl", skip_invalid);
        read_parts(text.as_bytes(), parts, &mut b)?;
        b.finish(Format::Jsonl)
    }

    #[test]
    fn any_split_reads_like_one_thread() {
        for lines in [1, 2, 12, 40, 200] {
            let mut text = String::from("\u{feff}");
            for k in 0..lines {
                text.push_str(&line(k * 31 + 7));
                text.push('\n');
            }
            for skip in [true, false] {
                let one = read_with(&text, 1, skip);
                for parts in 2..=6 {
                    let many = read_with(&text, parts, skip);
                    match (&one, &many) {
                        (Ok(x), Ok(y)) => assert_eq!(x, y, "{lines} lines, {parts} parts"),
                        (Err(x), Err(y)) => {
                            assert_eq!(
                                x.to_string(),
                                y.to_string(),
                                "{lines} lines, {parts} parts"
                            );
                        }
                        _ => panic!("{lines} lines, {parts} parts: {one:?} vs {many:?}"),
                    }
                }
            }
        }
    }

    #[test]
    fn split_lines_cuts_after_newlines_only() {
        let text = b"ab\ncd\n\nef";
        for parts in 1..=6 {
            let runs = split_lines(text, parts);
            assert_eq!(runs.concat(), text);
            assert!(runs.len() <= parts);
            for r in &runs[..runs.len() - 1] {
                assert!(r.ends_with(b"\n"), "{parts}: {runs:?}");
            }
        }
    }
}
