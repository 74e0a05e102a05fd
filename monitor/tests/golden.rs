//! Pins the task-file wire format, version 1, byte for byte (see docs/format.md).

#![allow(clippy::float_cmp)] // exact values are the point of these tests

use tp2p_monitor::{AcceptingWfa, Event, LoadError, Params, StoreError, TaskFile};

/// The paper's Example 2 as a v1 task file, written out by hand from docs/format.md.
const EXAMPLE2_V1: &[u8] = &[
    b'T', b'P', b'2', b'P', // magic
    0x01, // version 1 (varint)
    0x00, // kind 0: accepting WFA of sigma_max
    0x02, // 2 events in the vocabulary
    0x02, // |sigma_max| = 2
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xF4, 0x3F, // p = 1.25, f64 little-endian
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xE8, 0x3F, // c = 0.75
    0x02, // vocabulary: 2 names
    0x0A, b'p', b'i', b'c', b'k', b'u', b'p', b'_', b'b', b'o', b'x', // "pickup_box"
    0x09, b'o', b'p', b'e', b'n', b'_', b'd', b'o', b'o', b'r', // "open_door"
    0x02, 0x00, 0x01, // sigma_max = [0, 1]
];

fn example2() -> TaskFile<'static> {
    let wfa = AcceptingWfa::new(&[Event::new(0), Event::new(1)], 2, Params::paper()).unwrap();
    TaskFile::new(&["pickup_box", "open_door"], wfa).unwrap()
}

#[test]
fn example2_encodes_to_golden_bytes() {
    let task = example2();
    let mut buf = [0u8; 256];
    let bytes = task.store(&mut buf).unwrap();
    assert_eq!(bytes, EXAMPLE2_V1);
    assert!(EXAMPLE2_V1.len() <= task.encoded_len_bound());
}

#[test]
fn golden_bytes_decode_to_example2() {
    let task: TaskFile = TaskFile::load(EXAMPLE2_V1).unwrap();
    assert_eq!(task, example2());
    let mut m = task.monitor();
    m.run(&[Event::new(0), Event::new(0), Event::new(1)])
        .unwrap();
    assert_eq!(m.score(), 1.171875);
    assert_eq!(task.name(Event::new(1)), Some("open_door"));
    assert_eq!(task.name(Event::EPSILON), None);
    assert_eq!(task.event("Open_door"), None, "names are case-sensitive");
}

/// Multi-byte varints: 300 events, an id of 299 in sigma_max.
#[test]
fn varint_ids_and_counts() {
    let names: Vec<String> = (0..300).map(|i| format!("e{i}")).collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let wfa = AcceptingWfa::<4>::new(&[Event::new(299)], 300, Params::paper()).unwrap();
    let task = TaskFile::<4, 512>::new(&refs, wfa).unwrap();
    let mut buf = vec![0u8; task.encoded_len_bound()];
    let bytes = task.store(&mut buf).unwrap().to_vec();
    assert_eq!(
        &bytes[..8],
        &[b'T', b'P', b'2', b'P', 0x01, 0x00, 0xAC, 0x02]
    ); // 300 = 0xAC 0x02
    assert_eq!(bytes[8], 0x01);
    assert_eq!(&bytes[bytes.len() - 3..], &[0x01, 0xAB, 0x02]); // [299]
    assert_eq!(TaskFile::<4, 512>::load(&bytes).unwrap(), task);
    // The default firmware capacity (64 events) refuses it before decoding the body.
    assert_eq!(
        TaskFile::<4, 64>::load(&bytes),
        Err(LoadError::TooManyEvents { found: 300 })
    );
}

fn with(mut f: impl FnMut(&mut Vec<u8>)) -> Result<TaskFile<'static>, LoadError> {
    let mut v = EXAMPLE2_V1.to_vec();
    f(&mut v);
    let leaked: &'static [u8] = Box::leak(v.into_boxed_slice());
    TaskFile::load(leaked)
}

#[test]
fn every_validation_has_its_error() {
    use tp2p_monitor::{BuildError, ParamError};
    assert_eq!(with(|v| v[0] = b'X'), Err(LoadError::BadMagic));
    assert_eq!(TaskFile::<8, 8>::load(b"TP"), Err(LoadError::Truncated));
    assert_eq!(TaskFile::<8, 8>::load(b"PNG\x89"), Err(LoadError::BadMagic));
    assert_eq!(TaskFile::<8, 8>::load(b""), Err(LoadError::Truncated));
    assert_eq!(
        with(|v| v[4] = 2),
        Err(LoadError::UnsupportedVersion { found: 2 })
    );
    assert_eq!(
        with(|v| v[5] = 7),
        Err(LoadError::UnsupportedKind { found: 7 })
    );
    assert_eq!(with(|v| v.truncate(30)), Err(LoadError::Truncated));
    assert_eq!(with(|v| v.push(0)), Err(LoadError::TrailingBytes));
    assert_eq!(with(|v| v[7] = 3), Err(LoadError::LengthMismatch)); // header says |sigma_max| = 3
    assert_eq!(with(|v| v[6] = 1), Err(LoadError::LengthMismatch)); // header says 1 name
    assert_eq!(
        with(|v| v[6] = 65),
        Err(LoadError::TooManyEvents { found: 65 })
    );
    assert_eq!(
        with(|v| v[7] = 65),
        Err(LoadError::SequenceTooLong { found: 65 })
    );
    // p = 1.0 (0x3FF0...), c = 1.5 (0x3FF8...), p = NaN (0x7FF8...)
    assert_eq!(
        with(|v| v[14] = 0xF0),
        Err(LoadError::Invalid(BuildError::Param(ParamError::Progress)))
    );
    assert_eq!(
        with(|v| v[22..24].copy_from_slice(&[0xF8, 0x3F])),
        Err(LoadError::Invalid(BuildError::Param(
            ParamError::Stationary
        )))
    );
    assert_eq!(
        with(|v| v[14..16].copy_from_slice(&[0xF8, 0x7F])),
        Err(LoadError::Invalid(BuildError::Param(ParamError::Progress)))
    );
    // sigma_max = [0, 2]: 2 is not in the vocabulary.
    assert_eq!(
        with(|v| *v.last_mut().unwrap() = 2),
        Err(LoadError::Invalid(BuildError::EventOutOfRange {
            position: 1
        }))
    );
    // Byte offsets: 24 name count, 25 length 10, 26..36 "pickup_box", 36 length 9,
    // 37..46 "open_door", 46.. sigma_max.
    // The second name becomes "pickup_box" too.
    assert_eq!(
        with(|v| v.splice(36..46, *b"\x0Apickup_box").for_each(drop)),
        Err(LoadError::DuplicateName { event: 1 })
    );
    // Invalid UTF-8 in a name.
    assert_eq!(with(|v| v[26] = 0xFF), Err(LoadError::Malformed));
    // An empty name: "open_door" length prefix 0 and its bytes gone.
    assert_eq!(
        with(|v| {
            v.drain(37..46);
            v[36] = 0;
        }),
        Err(LoadError::EmptyName { event: 1 })
    );
    // Overlong varint in the version field.
    assert_eq!(
        with(|v| v.splice(4..5, [0xFF, 0xFF, 0xFF, 0xFF]).for_each(drop)),
        Err(LoadError::Malformed)
    );
}

#[test]
fn store_reports_a_small_buffer() {
    let task = example2();
    for len in 0..EXAMPLE2_V1.len() {
        let mut buf = vec![0u8; len];
        assert_eq!(
            task.store(&mut buf),
            Err(StoreError::BufferFull),
            "len {len}"
        );
    }
}

#[test]
fn error_messages_are_readable() {
    assert_eq!(
        LoadError::UnsupportedVersion { found: 9 }.to_string(),
        "unsupported task file version 9 (this build reads version 1)"
    );
    assert_eq!(
        LoadError::Invalid(tp2p_monitor::BuildError::EventOutOfRange { position: 3 }).to_string(),
        "invalid task: event at position 3 of sigma_max is not in the alphabet"
    );
}

/// `docs/example2.wfa` (used by the freestanding no_std check and the docs) is these bytes.
#[test]
fn committed_example_file_matches() {
    let file = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/example2.wfa")).unwrap();
    assert_eq!(file, EXAMPLE2_V1);
}
