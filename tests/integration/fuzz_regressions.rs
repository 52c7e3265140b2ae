//! The corpus of inputs that once crashed a reader or were rejected with the
//! wrong exit code (found by `tests/integration/fuzz.rs`), kept under
//! `tests/data/fuzz/<reader>/`: each must now be rejected as bad input
//! (exit code 2) without a panic.

use super::fuzz_common::{cameras, feed, judge, scratch, Reader};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

#[test]
fn every_corpus_input_is_rejected_as_bad_input() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz");
    let cams = cameras();
    let dir = scratch("regressions");
    let mut failures = Vec::new();
    let mut count = 0;
    for reader in Reader::ALL {
        let Ok(entries) = std::fs::read_dir(root.join(reader.name())) else {
            continue;
        };
        let mut files: Vec<_> = entries.filter_map(|e| e.ok()).map(|e| e.path()).collect();
        files.sort();
        for file in files {
            let bytes = std::fs::read(&file).expect("corpus file");
            count += 1;
            let outcome = catch_unwind(AssertUnwindSafe(|| feed(reader, &bytes, &dir, &cams)));
            let problem = match &outcome {
                Err(_) => Some("panicked".to_string()),
                Ok(Ok(())) => Some("accepted: corpus inputs are all bad".to_string()),
                Ok(r) => judge(r),
            };
            if let Some(p) = problem {
                failures.push(format!("{}: {p}", file.display()));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(count > 0, "no corpus under {}", root.display());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
