//! Arbitrary bytes never panic the loader; whatever loads re-encodes to a file that loads back
//! to the same task.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tp2p_monitor::TaskFile;

fuzz_target!(|data: &[u8]| {
    let Ok(task) = TaskFile::<16, 16>::load(data) else {
        return;
    };
    let mut buf = vec![0u8; task.encoded_len_bound()];
    let bytes = task.store(&mut buf).expect("bound suffices");
    let back = TaskFile::<16, 16>::load(bytes).expect("re-encoded task loads");
    assert_eq!(back, task);
});
