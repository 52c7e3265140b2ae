//! The camera-health sweep of `docs/health.md` (issue 25, item 16): camera
//! faults of growing size in the simulated ring scene, each tracked with
//! and without `tracker.health_protect`, on the library's public API only.
//!
//! ```sh
//! cargo run --release --example health_sweep            # the whole table
//! cargo run --release --example health_sweep -- --quick # seed 1 only
//! ```
//!
//! Every scene is what `track simulate --ring 4 --people 6 --frames 300
//! --seed S --area A --fault F` writes (the dataset goes through its files,
//! as on the command line); it is run as `track --config D/config.toml`
//! with `tracker.health_protect` true and false, and scored against its
//! ground truth with CLEAR MOT (GIoU, threshold 0.5). The table says how
//! the faulty camera ended (protected run), whether a healthy camera ever
//! left `ok` (each run), and the MOTA of both runs. The program exits with
//! an error when a healthy camera of the protected run (the default) ends
//! anything but `ok` or the protected MOTA falls more than 0.5 below the
//! unprotected one: the two things the sweep must show.

mod common;

use std::fmt::Write as _;
use std::path::Path;

use common::{load_sequence, machine};
use track::app::config::Config;
use track::app::pipeline;
use track::eval::mot::{self, Distance};
use track::sim::{self, fault, SimConfig};
use track::tracker::health::{CameraHealth, CameraStatus};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Faults swept (the camera, the kind and its size), all from frame 100.
const FAULTS: &[&str] = &[
    "sim2:rotate:100:0.5",
    "sim2:rotate:100:1",
    "sim2:rotate:100:2",
    "sim2:rotate:100:3",
    "sim2:rotate:100:5",
    "sim2:rotate:100:7",
    "sim2:rotate:100:10",
    "sim2:rotate:100:-3",
    "sim3:lag:100:1",
    "sim3:lag:100:2",
    "sim3:lag:100:3",
    "sim3:lag:100:4",
    "sim3:lag:100:5",
    "sim1:freeze:50",
    "sim4:dead:50",
];

/// Areas of the scene (`--area`).
const AREAS: &[[f64; 2]] = &[[6.0, 6.0], [8.0, 8.0]];

/// Seeds of the scene.
const SEEDS: &[u64] = &[1, 2, 3];

/// Largest loss of MOTA (points) the protection may cost.
const MOTA_SLACK: f64 = 0.5;

/// One fault case, tracked both ways.
struct Case {
    fault: Option<String>,
    area: [f64; 2],
    seed: u64,
    /// Camera index of the fault.
    faulty: Option<usize>,
    protected: Outcome,
    unprotected: Outcome,
}

/// One run of a case.
struct Outcome {
    mota: f64,
    cameras: Vec<CameraHealth>,
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    if let Some(a) = args.iter().find(|a| *a != "--quick") {
        return Err(format!("unexpected argument `{a}` (usage: health_sweep [--quick])").into());
    }
    let seeds: &[u64] = if quick { &SEEDS[..1] } else { SEEDS };
    let scratch = std::env::temp_dir().join(format!("track-health-sweep-{}", std::process::id()));
    let start = std::time::Instant::now();
    let mut cases = Vec::new();
    for &area in AREAS {
        for &seed in seeds {
            for fault in std::iter::once(None).chain(FAULTS.iter().map(|f| Some(*f))) {
                cases.push(run_case(&scratch, fault, area, seed)?);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    let (text, failures) = table(&cases);
    println!("{text}");
    println!(
        "{} scenes, {} tracker runs in {:.1} s on {}",
        cases.len(),
        2 * cases.len(),
        start.elapsed().as_secs_f64(),
        machine()
    );
    if failures > 0 {
        return Err(format!("{failures} cases break the sweep's two conditions").into());
    }
    Ok(())
}

/// Simulates one scene into `scratch` and tracks it both ways.
fn run_case(scratch: &Path, fault: Option<&str>, area: [f64; 2], seed: u64) -> Res<Case> {
    let cameras = sim::ring_cameras(4, area[0], area[1]);
    let names: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
    let faults = match fault {
        Some(f) => vec![fault::parse_fault(f, &names)?],
        None => Vec::new(),
    };
    let faulty = faults.first().map(|f| f.camera);
    let cfg = SimConfig {
        people: 6,
        frames: 300,
        seed,
        area: [0.0, area[0], 0.0, area[1]],
        faults,
        ..SimConfig::default()
    };
    let dir = scratch.join(format!(
        "{}-{}x{}-{seed}",
        fault.unwrap_or("none").replace(':', "_"),
        area[0],
        area[1]
    ));
    let _ = std::fs::remove_dir_all(&dir);
    sim::write_dataset(&cameras, &cfg, &dir)?;
    let gt = mot::read_boxes(&dir.join("gt_world.txt"))?;
    let run = |protect: bool| -> Res<Outcome> {
        let set = [format!("tracker.health_protect={protect}")];
        let cfg = Config::load_with(&dir.join("config.toml"), &set)?;
        let (cameras, frames) = load_sequence(&cfg)?;
        let (rows, summary) = pipeline::track_rows(&cfg, cameras, frames)?;
        let scores = mot::evaluate(&gt, &rows, Distance::Giou, 0.5);
        Ok(Outcome {
            mota: scores.mota,
            cameras: summary.cameras,
        })
    };
    let case = Case {
        fault: fault.map(String::from),
        area,
        seed,
        faulty,
        protected: run(true)?,
        unprotected: run(false)?,
    };
    std::fs::remove_dir_all(&dir)?;
    Ok(case)
}

/// How camera `h` ended: `status@since`, and `(events)` when it changed
/// more than once.
fn ended(h: &CameraHealth) -> String {
    let mut s = h.status.name().to_string();
    if h.status != CameraStatus::Ok {
        let _ = write!(s, "@{}", h.since_frame);
    }
    if h.events.len() > 1 {
        let _ = write!(s, " ({} changes)", h.events.len());
    }
    s
}

/// The markdown table and the number of cases that break a condition.
fn table(cases: &[Case]) -> (String, usize) {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| fault | area | seed | faulty camera ends | first flagged | healthy cameras, protected | healthy cameras, unprotected | MOTA protected | MOTA unprotected | difference |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|");
    let mut failures = 0;
    let mut worst: f64 = f64::INFINITY;
    for c in cases {
        let faulty = c
            .faulty
            .map_or("—".to_string(), |k| ended(&c.protected.cameras[k]));
        // The detection latency: the frame of the faulty camera's first
        // change of state (protected run).
        let first = c
            .faulty
            .and_then(|k| c.protected.cameras[k].events.first())
            .map_or("—".to_string(), |e| e.frame.to_string());
        // A healthy camera must end `ok` (in the protected run, the
        // default); every state it left and came back from is shown.
        let healthy = |run: &Outcome| {
            let notes: Vec<String> = run
                .cameras
                .iter()
                .enumerate()
                .filter(|(k, h)| Some(*k) != c.faulty && !h.events.is_empty())
                .map(|(_, h)| format!("{}: {}", h.name, ended(h)))
                .collect();
            if notes.is_empty() {
                "all `ok`, no event".to_string()
            } else {
                notes.join("; ")
            }
        };
        let broken = c
            .protected
            .cameras
            .iter()
            .enumerate()
            .any(|(k, h)| Some(k) != c.faulty && h.status != CameraStatus::Ok);
        let diff = c.protected.mota - c.unprotected.mota;
        worst = worst.min(diff);
        let bad_mota = diff < -MOTA_SLACK;
        if broken || bad_mota {
            failures += 1;
        }
        let _ = writeln!(
            out,
            "| {} | {}x{} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:+.2}{} |",
            c.fault.as_deref().unwrap_or("none"),
            c.area[0],
            c.area[1],
            c.seed,
            faulty,
            first,
            healthy(&c.protected),
            healthy(&c.unprotected),
            c.protected.mota,
            c.unprotected.mota,
            diff,
            if broken || bad_mota { " **fails**" } else { "" }
        );
    }
    let _ = writeln!(
        out,
        "\nWorst difference (protected - unprotected): {worst:+.2} MOTA points; {failures} of {} cases fail.",
        cases.len()
    );
    (out, failures)
}
