//! The JSON Lines reader: one judgment object per line, parsed in place with serde visitors
//! that record *which* rule was broken, so errors carry `serde_json`'s column and our wording.

use std::borrow::Cow;
use std::cell::Cell;
use std::fmt;
use std::io::BufRead;

use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};

use super::{Builder, DatasetError, Field as Key, Parsed, Problem, char_column, check_event, utf8};

/// The problem a visitor found; `serde_json`'s error only carries a message and a position, so
/// the kind travels beside it.
type Slot = Cell<Option<Problem>>;

fn fail<E: de::Error>(slot: &Slot, problem: Problem) -> E {
    let msg = problem.to_string();
    slot.set(Some(problem));
    E::custom(msg)
}

/// Reads JSON Lines from `reader` into `b`.
pub(super) fn read(mut reader: impl BufRead, b: &mut Builder) -> Result<(), DatasetError> {
    let mut buf = Vec::new();
    let mut line_no = 0usize;
    let slot = Slot::new(None);
    loop {
        buf.clear();
        let n = reader.read_until(b'\n', &mut buf).map_err(|e| b.io(e))?;
        if n == 0 {
            return Ok(());
        }
        line_no += 1;
        let mut bytes = buf.as_slice();
        if let Some(rest) = bytes.strip_suffix(b"\n") {
            bytes = rest;
        }
        if let Some(rest) = bytes.strip_suffix(b"\r") {
            bytes = rest;
        }
        let mut bom = 0;
        if line_no == 1
            && let Some(rest) = bytes.strip_prefix("\u{feff}".as_bytes())
        {
            bytes = rest;
            bom = 1;
        }
        let line = match utf8(bytes) {
            Ok(s) => s,
            Err(column) => {
                b.reject(line_no, column + bom, Problem::NotUtf8)?;
                continue;
            }
        };
        if line.trim().is_empty() {
            continue;
        }
        if let Some(id) = retraction(line) {
            b.retract(line_no, id)?;
            continue;
        }
        match parse_line(line, &slot) {
            Ok(raw) => b.add(Parsed {
                line: line_no,
                preferred: &raw.preferred,
                rejected: &raw.rejected,
                tie: raw.tie,
                annotator: raw.annotator.map(Cow::into_owned),
                time_s: raw.time_s,
                id: raw.id,
            })?,
            Err(e) => {
                let problem = slot.take().unwrap_or_else(|| Problem::Json {
                    message: strip_position(&e.to_string()),
                });
                let column = token_start(line, e.column(), &problem);
                b.reject(line_no, char_column(line, column) + bom, problem)?;
            }
        }
    }
}

/// The id of a retraction record, `{"retract": "<id>"}` (an undo: see the module docs of
/// [`super`]), or `None` if the line is not one.
fn retraction(line: &str) -> Option<String> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Retraction {
        retract: String,
    }
    if !line.contains("\"retract\"") {
        return None;
    }
    serde_json::from_str::<Retraction>(line)
        .ok()
        .map(|r| r.retract)
}

fn parse_line<'a>(line: &'a str, slot: &Slot) -> Result<Raw<'a>, serde_json::Error> {
    slot.set(None);
    let mut de = serde_json::Deserializer::from_str(line);
    let raw = JudgmentSeed { slot }.deserialize(&mut de)?;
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

/// One judgment line, borrowing event names from the line when they have no escapes.
struct Raw<'a> {
    preferred: Vec<Cow<'a, str>>,
    rejected: Vec<Cow<'a, str>>,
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
        let slot = self.slot;
        let mut seen = [false; 6];
        let mut preferred = None;
        let mut rejected = None;
        let mut raw = Raw {
            preferred: Vec::new(),
            rejected: Vec::new(),
            tie: false,
            annotator: None,
            time_s: None,
            id: None,
        };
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
                Key::Preferred => preferred = Some(map.next_value_seed(Events(field))?),
                Key::Rejected => rejected = Some(map.next_value_seed(Events(field))?),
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

struct Events<'s>(Field<'s>);

impl<'de> DeserializeSeed<'de> for Events<'_> {
    type Value = Vec<Cow<'de, str>>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl Events<'_> {
    fn wrong<E: de::Error>(&self, found: &str) -> E {
        self.0.wrong_value("a JSON array of event names", found)
    }
}

impl<'de> Visitor<'de> for Events<'_> {
    type Value = Vec<Cow<'de, str>>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an array of event names")
    }

    reject!('de; bool, num, str, null, map);

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(4).min(64));
        while let Some(name) = seq.next_element_seed(EventName(self.0))? {
            out.push(name);
        }
        Ok(out)
    }
}

struct EventName<'s>(Field<'s>);

impl<'de> DeserializeSeed<'de> for EventName<'_> {
    type Value = Cow<'de, str>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl EventName<'_> {
    fn wrong<E: de::Error>(&self, found: &str) -> E {
        self.0.wrong_value("an event name (a string)", found)
    }

    fn check<E: de::Error>(&self, s: &str) -> Result<(), E> {
        check_event(self.0.field, s).map_err(|p| fail(self.0.slot, p))
    }
}

impl<'de> Visitor<'de> for EventName<'_> {
    type Value = Cow<'de, str>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an event name")
    }

    reject!('de; bool, num, null, seq, map);

    fn visit_borrowed_str<E: de::Error>(self, s: &'de str) -> Result<Self::Value, E> {
        self.check(s)?;
        Ok(Cow::Borrowed(s))
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
        self.check(s)?;
        Ok(Cow::Owned(s.to_string()))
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

const SECONDS: &str = "a non-negative number of seconds";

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
