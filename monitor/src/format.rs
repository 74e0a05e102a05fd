//! The task file: a postcard encoding of the accepting WFA and its vocabulary, read with no heap.
//!
//! The wire format is specified, with golden bytes, in `docs/format.md`. In short: a header
//! (`magic = b"TP2P"`, `version`, `kind`, vocabulary size, `|sigma_max|`) and a body (`p`, `c`
//! as little-endian f64, the vocabulary as length-prefixed UTF-8 strings, `sigma_max` as varint
//! ids). The header is checked before the body is decoded, so capacity problems are reported
//! as such. Names are borrowed from the input bytes: loading copies nothing but the sequence.

use serde::{Deserialize, Serialize};

use crate::{AcceptingWfa, Event, LoadError, Monitor, Params, StoreError, UnknownEvent};

/// First four bytes of every task file.
pub const FORMAT_MAGIC: [u8; 4] = *b"TP2P";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u16 = 1;
/// Automaton kind tag for the accepting WFA of `sigma_max` (Def. 4.3), the only kind in v1.
pub const KIND_ACCEPTING: u8 = 0;
/// Default capacity for `sigma_max` length and vocabulary size.
pub const DEFAULT_CAPACITY: usize = 64;

#[derive(Serialize, Deserialize)]
struct Header {
    magic: [u8; 4],
    version: u16,
    kind: u8,
    n_events: u16,
    sigma_len: u16,
}

#[derive(Serialize)]
struct BodyOut<'a> {
    progress: f64,
    stationary: f64,
    vocabulary: &'a [&'a str],
    sigma_max: &'a [Event],
}

#[derive(Deserialize)]
struct BodyIn<'a, const L: usize, const V: usize> {
    progress: f64,
    stationary: f64,
    #[serde(borrow)]
    vocabulary: heapless::Vec<&'a str, V>,
    sigma_max: heapless::Vec<Event, L>,
}

/// A task: the accepting WFA of `sigma_max` (at most `L` events) and the names of its
/// `n_events <= V` events. Names borrow from the bytes the file was loaded from.
///
/// ```
/// use tp2p_monitor::{AcceptingWfa, Event, Params, TaskFile};
/// let wfa = AcceptingWfa::new(&[Event::new(0), Event::new(1)], 2, Params::paper())?;
/// let task: TaskFile = TaskFile::new(&["pickup_box", "open_door"], wfa)?;
/// let mut buf = [0u8; 128];
/// let bytes = task.store(&mut buf)?;
/// let loaded: TaskFile = TaskFile::load(bytes)?;
/// assert_eq!(loaded, task);
/// let mut m = loaded.monitor();
/// m.run(&[loaded.event("pickup_box").unwrap(), loaded.event("open_door").unwrap()])?;
/// assert_eq!(m.score(), 1.5625);
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TaskFile<'a, const L: usize = DEFAULT_CAPACITY, const V: usize = DEFAULT_CAPACITY> {
    vocabulary: heapless::Vec<&'a str, V>,
    wfa: AcceptingWfa<L>,
}

fn check_names(names: &[&str]) -> Result<(), LoadError> {
    for (event, (i, name)) in (0u16..).zip(names.iter().enumerate()) {
        if name.is_empty() {
            return Err(LoadError::EmptyName { event });
        }
        if names.iter().take(i).any(|earlier| earlier == name) {
            return Err(LoadError::DuplicateName { event });
        }
    }
    Ok(())
}

fn postcard_error(e: &postcard::Error) -> LoadError {
    match e {
        postcard::Error::DeserializeUnexpectedEnd => LoadError::Truncated,
        _ => LoadError::Malformed,
    }
}

impl<'a, const L: usize, const V: usize> TaskFile<'a, L, V> {
    /// Pairs an automaton with the names of its events (`vocabulary[i]` names event `i`).
    ///
    /// # Errors
    /// [`LoadError::TooManyEvents`] if the vocabulary exceeds `V`, [`LoadError::LengthMismatch`]
    /// if its size is not the alphabet size, [`LoadError::EmptyName`] /
    /// [`LoadError::DuplicateName`] for bad names.
    pub fn new(vocabulary: &[&'a str], wfa: AcceptingWfa<L>) -> Result<Self, LoadError> {
        let found = u16::try_from(vocabulary.len()).unwrap_or(u16::MAX);
        if vocabulary.len() > V {
            return Err(LoadError::TooManyEvents { found });
        }
        if found != wfa.n_events() {
            return Err(LoadError::LengthMismatch);
        }
        check_names(vocabulary)?;
        let mut v = heapless::Vec::new();
        v.extend_from_slice(vocabulary)
            .map_err(|_| LoadError::TooManyEvents { found })?;
        Ok(Self { vocabulary: v, wfa })
    }

    /// Decodes and validates a task file. Never panics, whatever the bytes.
    ///
    /// # Errors
    /// A [`LoadError`] naming the first problem found: magic, version, kind, capacity, then
    /// the body's encoding, then its meaning (`p`, `c`, names, event ids).
    pub fn load(bytes: &'a [u8]) -> Result<Self, LoadError> {
        match bytes.get(..FORMAT_MAGIC.len()) {
            Some(m) if m == FORMAT_MAGIC => {}
            None if FORMAT_MAGIC.starts_with(bytes) => return Err(LoadError::Truncated),
            _ => return Err(LoadError::BadMagic),
        }
        let (h, rest) =
            postcard::take_from_bytes::<Header>(bytes).map_err(|e| postcard_error(&e))?;
        if h.version != FORMAT_VERSION {
            return Err(LoadError::UnsupportedVersion { found: h.version });
        }
        if h.kind != KIND_ACCEPTING {
            return Err(LoadError::UnsupportedKind { found: h.kind });
        }
        if usize::from(h.n_events) > V {
            return Err(LoadError::TooManyEvents { found: h.n_events });
        }
        if usize::from(h.sigma_len) > L {
            return Err(LoadError::SequenceTooLong { found: h.sigma_len });
        }
        let (body, rest) = postcard::take_from_bytes::<BodyIn<'a, L, V>>(rest).map_err(|e| {
            // heapless reports more elements than the capacity as a custom serde error; the
            // header promised fewer, so the counts disagree.
            if matches!(e, postcard::Error::SerdeDeCustom) {
                LoadError::LengthMismatch
            } else {
                postcard_error(&e)
            }
        })?;
        if !rest.is_empty() {
            return Err(LoadError::TrailingBytes);
        }
        if body.vocabulary.len() != usize::from(h.n_events)
            || body.sigma_max.len() != usize::from(h.sigma_len)
        {
            return Err(LoadError::LengthMismatch);
        }
        let params =
            Params::new(body.progress, body.stationary).map_err(crate::BuildError::from)?;
        let wfa = AcceptingWfa::new(&body.sigma_max, h.n_events, params)?;
        check_names(&body.vocabulary)?;
        Ok(Self {
            vocabulary: body.vocabulary,
            wfa,
        })
    }

    /// Encodes the task into `buf` and returns the used prefix.
    /// [`TaskFile::encoded_len_bound`] bytes always suffice.
    ///
    /// # Errors
    /// [`StoreError::BufferFull`] if `buf` is too small.
    pub fn store<'b>(&self, buf: &'b mut [u8]) -> Result<&'b mut [u8], StoreError> {
        let n_events = self.wfa.n_events();
        let sigma_len = self.wfa.len();
        let header = Header {
            magic: FORMAT_MAGIC,
            version: FORMAT_VERSION,
            kind: KIND_ACCEPTING,
            n_events,
            sigma_len,
        };
        let body = BodyOut {
            progress: self.wfa.params().progress(),
            stationary: self.wfa.params().stationary(),
            vocabulary: &self.vocabulary,
            sigma_max: self.wfa.sigma_max(),
        };
        let map = |e| match e {
            postcard::Error::SerializeBufferFull => StoreError::BufferFull,
            _ => StoreError::Unencodable,
        };
        let head_len = postcard::to_slice(&header, buf).map_err(map)?.len();
        let tail = buf.get_mut(head_len..).ok_or(StoreError::BufferFull)?;
        let body_len = postcard::to_slice(&body, tail).map_err(map)?.len();
        buf.get_mut(..head_len + body_len)
            .ok_or(StoreError::BufferFull)
    }

    /// An upper bound on the encoded size in bytes.
    pub fn encoded_len_bound(&self) -> usize {
        // Header: 4 magic + 3 version + 1 kind + 3 + 3 counts. Body: 16 for p and c, a varint
        // length prefix (at most 10 bytes) per sequence and per name, up to 3 bytes per id.
        let names: usize = self.vocabulary.iter().map(|n| n.len() + 10).sum();
        14 + 16 + 10 + names + 10 + 3 * self.wfa.sigma_max().len()
    }

    /// The event names; `vocabulary()[i]` names event `i`.
    pub fn vocabulary(&self) -> &[&'a str] {
        &self.vocabulary
    }

    /// The id of the event called `name` (case-sensitive).
    pub fn event(&self, name: &str) -> Option<Event> {
        let i = self.vocabulary.iter().position(|n| *n == name)?;
        u16::try_from(i).ok().map(Event::new)
    }

    /// The event `name` stands for under `rule` ([`UnknownEvent::resolve`]): its id if the
    /// vocabulary has it, else [`Event::OTHER`], ε, or `None` (refused).
    pub fn resolve(&self, name: &str, rule: UnknownEvent) -> Option<Event> {
        rule.resolve(self.event(name))
    }

    /// The name of `e`, or `None` for ε and unknown ids.
    pub fn name(&self, e: Event) -> Option<&'a str> {
        self.vocabulary.get(e.index()?).copied()
    }

    /// The automaton.
    pub const fn wfa(&self) -> &AcceptingWfa<L> {
        &self.wfa
    }

    /// A fresh monitor for this task.
    pub fn monitor(&self) -> Monitor<L> {
        self.wfa.monitor()
    }
}
