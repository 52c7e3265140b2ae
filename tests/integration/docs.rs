//! The README against the code: the configuration tables are the ones the
//! code renders, every command and every `stats` counter is documented, and
//! the library example compiles and runs.

use std::path::Path;
use std::process::Command;

fn readme() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap()
}

#[test]
fn readme_config_tables_are_the_generated_ones() {
    let text = readme();
    let fresh = track::app::config::reference::update(&text).unwrap();
    assert!(
        fresh == text,
        "README.md's configuration tables differ from src/app/config/reference.rs: \
         run `cargo run -- config-reference --update README.md`"
    );
}

#[test]
fn readme_lists_every_command() {
    let out = Command::new(env!("CARGO_BIN_EXE_track"))
        .arg("--help")
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    let commands: Vec<&str> = help
        .split("Commands:")
        .nth(1)
        .unwrap()
        .lines()
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert!(commands.len() >= 9, "{commands:?}");
    let text = readme();
    let table = text.split("## Commands").nth(1).unwrap();
    let table = table.split("\n## ").next().unwrap();
    for c in commands {
        let row = if c == "run" {
            "| `track --config FILE` / `track run".to_string()
        } else {
            format!("| `track {c}")
        };
        assert!(
            table.contains(&row),
            "`track {c}` missing from README's commands table"
        );
    }
}

#[test]
fn readme_documents_every_stats_counter() {
    let stats = serde_json::to_value(track::tracker::Stats::default()).unwrap();
    let text = readme();
    for key in stats.as_object().unwrap().keys() {
        assert!(
            text.contains(&format!("`{key}`")),
            "stats key `{key}` not in README"
        );
    }
}

/// README "Library use", run on CMC1 (the output files go to a temp folder).
#[test]
fn readme_library_example_runs() -> track::Result<()> {
    use track::app::pipeline::{self, RunOptions};
    use track::app::source;

    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("track-docs-{}", std::process::id()));
    let tracks = dir.join("t.csv");
    let set = format!("output.tracks={:?}", tracks.to_string_lossy());
    let mut cfg = track::Config::load_with(&root.join("configs/cmc1.toml"), &[set])?;
    cfg.output.poses = None;
    let summary = pipeline::run(&cfg, &RunOptions::default())?;
    assert!(summary.frames > 0 && summary.tracks_output > 0);

    let (cameras, frames) = source::open(&cfg)?;
    let mut tracker = cfg.tracker(cameras);
    let mut rows = 0;
    for frame in frames {
        let frame = frame?;
        for t in tracker.step(&frame) {
            rows += 1;
            assert!(t.id > 0 && t.centre.iter().all(|v| v.is_finite()));
        }
    }
    assert!(rows > 0);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
