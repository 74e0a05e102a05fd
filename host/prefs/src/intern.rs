//! Interning of event names and words, so that identical words become the same item.
//!
//! Words are interned as sequences of event ids; that keeps each lookup to one hash of a few
//! integers and avoids allocating a `Vec<String>` per judgment.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A small, fast, non-cryptographic hasher (the rustc "Fx" hash). Inputs are the user's own
/// files, so hash flooding is not a concern.
#[derive(Default, Clone, Copy)]
pub(super) struct FxHasher(u64);

const SEED: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl FxHasher {
    fn add(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(SEED);
    }
}

impl Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut b = [0u8; 8];
            b.copy_from_slice(c);
            self.add(u64::from_le_bytes(b));
        }
        let rest = chunks.remainder();
        if !rest.is_empty() {
            let mut b = [0u8; 8];
            b[..rest.len()].copy_from_slice(rest);
            self.add(u64::from_le_bytes(b));
        }
    }

    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }

    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }

    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }

    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

type FxBuild = BuildHasherDefault<FxHasher>;

/// Event names and words seen so far, each numbered in order of first appearance.
#[derive(Default)]
pub(super) struct Interner {
    event_ids: HashMap<Box<str>, u32, FxBuild>,
    event_names: Vec<Box<str>>,
    word_ids: HashMap<Box<[u32]>, usize, FxBuild>,
    words: Vec<Box<[u32]>>,
    buf: Vec<u32>,
}

impl Interner {
    /// The item number of the word `events`, adding it if new.
    pub(super) fn word<'s>(&mut self, events: impl IntoIterator<Item = &'s str>) -> usize {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        buf.extend(events.into_iter().map(|name| self.event(name)));
        let item = self.word_of(&buf);
        self.buf = buf;
        item
    }

    /// The id of the event `name`, adding it if new.
    pub(super) fn event(&mut self, name: &str) -> u32 {
        if let Some(&id) = self.event_ids.get(name) {
            return id;
        }
        // More than 2^32 distinct event names cannot fit in memory next to their judgments;
        // saturating keeps this panic-free regardless.
        let id = u32::try_from(self.event_names.len()).unwrap_or(u32::MAX);
        self.event_names.push(name.into());
        self.event_ids.insert(name.into(), id);
        id
    }

    /// The name of event `id` (empty for an id never given out).
    pub(super) fn name(&self, id: u32) -> &str {
        self.event_names.get(id as usize).map_or("", |n| n)
    }

    /// The item number of the word of event ids `ids`, adding it if new.
    pub(super) fn word_of(&mut self, ids: &[u32]) -> usize {
        if let Some(&item) = self.word_ids.get(ids) {
            return item;
        }
        let item = self.words.len();
        let word: Box<[u32]> = ids.into();
        self.words.push(word.clone());
        self.word_ids.insert(word, item);
        item
    }

    /// Whether no word was interned yet.
    pub(super) fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    /// This interner's number for `other`'s item `item`, adding the word if new; `memo` caches
    /// the answers by `other`'s item number (start with it empty, and keep it for one `other`).
    pub(super) fn absorb(
        &mut self,
        other: &Self,
        item: usize,
        memo: &mut Vec<Option<usize>>,
    ) -> usize {
        if memo.len() < other.words.len() {
            memo.resize(other.words.len(), None);
        }
        if let Some(Some(mine)) = memo.get(item) {
            return *mine;
        }
        let ids = other.words.get(item).map_or(&[][..], |w| &w[..]);
        let mine = self.word(ids.iter().map(|&id| other.name(id)));
        if let Some(slot) = memo.get_mut(item) {
            *slot = Some(mine);
        }
        mine
    }

    /// The items as words of event names, in item order.
    pub(super) fn into_items(self) -> Vec<Vec<String>> {
        let names = self.event_names;
        self.words
            .iter()
            .map(|w| {
                w.iter()
                    .filter_map(|&id| names.get(id as usize).map(|n| String::from(&**n)))
                    .collect()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_words_share_an_item_and_numbering_follows_first_appearance() {
        let mut i = Interner::default();
        assert_eq!(i.word(["a", "b"]), 0);
        assert_eq!(i.word(["b", "a"]), 1);
        assert_eq!(i.word([]), 2);
        assert_eq!(i.word(["a", "b"]), 0);
        assert_eq!(i.word(["a"]), 3);
        assert_eq!(i.word([]), 2);
        assert_eq!(
            i.into_items(),
            vec![
                vec!["a".to_string(), "b".to_string()],
                vec!["b".to_string(), "a".to_string()],
                vec![],
                vec!["a".to_string()],
            ]
        );
    }

    #[test]
    fn event_names_are_case_sensitive() {
        let mut i = Interner::default();
        assert_eq!(i.word(["Open"]), 0);
        assert_eq!(i.word(["open"]), 1);
    }
}
