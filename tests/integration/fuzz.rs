//! Mutation fuzzing of every reader with proptest: valid small files are
//! mutated (bit flips, truncation, numbers replaced by NaN/1e308/-0/huge
//! integers, fields deleted, lines repeated or swapped, structural bytes
//! inserted) and fed to the reader, which must not panic and must reject
//! what it rejects as bad input (exit code 2), never as an internal error.
//!
//! CI runs 256 cases per reader from a fixed seed (a few seconds in all).
//! Locally, `TRACK_FUZZ_CASES=100000 TRACK_FUZZ_SEED=7 cargo test --test integration fuzz`
//! explores more; a failing input is shrunk and its bytes are written to
//! `target/fuzz-failures/<reader>.bin`, ready to join the corpus under
//! `tests/data/fuzz/<reader>/` (see `docs/fuzzing.md`).

use super::fuzz_common::{cameras, feed, judge, mutate, scratch, Op, Reader, NUMBERS, STRUCTURAL};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        1 => (any::<usize>(), 0u8..8).prop_map(|(i, b)| Op::Flip(i, b)),
        1 => any::<usize>().prop_map(Op::Truncate),
        // Numbers are the commonest way real files go wrong: weight them up.
        3 => (any::<usize>(), 0..NUMBERS.len()).prop_map(|(i, k)| Op::Number(i, k)),
        2 => any::<usize>().prop_map(Op::Delete),
        1 => any::<usize>().prop_map(Op::Duplicate),
        1 => any::<usize>().prop_map(Op::Swap),
        1 => (any::<usize>(), 0..STRUCTURAL.len()).prop_map(|(i, k)| Op::Insert(i, k)),
    ]
}

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|v| v.trim().parse().ok())
}

fn fuzz(reader: Reader) {
    let config = Config {
        cases: env_u64("TRACK_FUZZ_CASES").unwrap_or(256) as u32,
        rng_seed: RngSeed::Fixed(env_u64("TRACK_FUZZ_SEED").unwrap_or(0x5eed)),
        // The corpus under tests/data/fuzz is kept by hand, with the fix.
        failure_persistence: None,
        ..Config::default()
    };
    let seeds = reader.seeds();
    let cams = cameras();
    let dir = scratch(reader.name());
    let strategy = (0..seeds.len(), prop::collection::vec(op(), 1..6));
    let result = TestRunner::new(config).run(&strategy, |(seed, ops)| {
        let bytes = mutate(seeds[seed].as_bytes(), &ops);
        let outcome = catch_unwind(AssertUnwindSafe(|| feed(reader, &bytes, &dir, &cams)));
        let problem = match &outcome {
            Err(_) => Some("panicked".to_string()),
            Ok(r) => judge(r),
        };
        if let Some(problem) = problem {
            save_failure(reader, &bytes);
            return Err(TestCaseError::fail(format!(
                "{}: {problem}; input {:?}",
                reader.name(),
                String::from_utf8_lossy(&bytes)
            )));
        }
        Ok(())
    });
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = result {
        panic!("{e}");
    }
}

/// Overwritten on every failing case, so after shrinking it holds the
/// smallest input found.
fn save_failure(reader: Reader, bytes: &[u8]) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-failures");
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(dir.join(format!("{}.bin", reader.name())), bytes);
}

#[test]
fn fuzz_cameras() {
    fuzz(Reader::Cameras);
}

#[test]
fn fuzz_motchallenge() {
    fuzz(Reader::MotChallenge);
}

#[test]
fn fuzz_openpose() {
    fuzz(Reader::OpenPose);
}

#[test]
fn fuzz_jsonl() {
    fuzz(Reader::Jsonl);
}

#[test]
fn fuzz_config() {
    fuzz(Reader::Config);
}

#[test]
fn fuzz_boxes() {
    fuzz(Reader::Boxes);
}

#[test]
fn fuzz_poses() {
    fuzz(Reader::Poses);
}

/// The seeds themselves are valid: otherwise the fuzzer would only ever
/// explore the first error path.
#[test]
fn seeds_are_accepted() {
    let cams = cameras();
    let dir = scratch("seeds");
    for reader in Reader::ALL {
        for seed in reader.seeds() {
            let outcome = feed(reader, seed.as_bytes(), &dir, &cams);
            if let Err(e) = outcome {
                panic!("{} seed rejected: {e}", reader.name());
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
