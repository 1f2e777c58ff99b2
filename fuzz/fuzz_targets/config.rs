//! libFuzzer target over the config path: bytes → config text + `--set` arguments (split on
//! 0xFF) → `plan::io::config::parse`. The properties checked are in `../check.rs`, shared with
//! `tests/suite/fuzz_corpus.rs`, which replays the corpus on stable in `cargo test`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../check.rs"]
mod check;

fuzz_target!(|data: &[u8]| {
    check::check_bytes(data);
});
