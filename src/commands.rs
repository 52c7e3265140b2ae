//! One function per subcommand: turn CLI arguments into library calls and
//! print the results.

use crate::cli::{ConvertArgs, DistanceArg, EvalArgs, EvalPoseArgs, JointsArg, RunArgs};
use track::config::Config;
use track::eval::{mot, pose};
use track::pipeline::{self, RunOptions};
use track::{Error, Result};

/// `track run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let Some(path) = &args.config else {
        return Err(Error::Config {
            path: "<command line>".into(),
            key: "--config".into(),
            message:
                "no config file given (try `track --config configs/cmc1.toml`, or `track --help`)"
                    .into(),
        });
    };
    let mut cfg = Config::load_with(path, &args.set)?;
    if let Some(t) = &args.tracks {
        cfg.output.tracks = Some(t.clone());
    }
    if let Some(p) = &args.poses {
        cfg.output.poses = Some(p.clone());
    }
    let summary = pipeline::run(
        &cfg,
        &RunOptions {
            progress: !args.quiet,
        },
    )?;
    if !args.quiet {
        eprintln!(
            "{}: {} frames, {} tracks started, {} output; tracker {:.3} s ({:.0} frames/s)",
            path.display(),
            summary.frames,
            summary.tracks_started,
            summary.tracks_output,
            summary.tracker_seconds,
            summary.fps_tracker
        );
    }
    if args.json {
        println!("{}", json(&summary)?);
    }
    Ok(())
}

/// `track eval`.
pub fn eval(args: &EvalArgs) -> Result<()> {
    let gt = mot::read_boxes(&args.gt)?;
    let est = mot::read_boxes(&args.tracks)?;
    let (distance, default) = match args.distance {
        DistanceArg::Giou => (mot::Distance::Giou, 0.5),
        DistanceArg::Ground => (mot::Distance::Ground, 1.0),
    };
    let scores = mot::evaluate(&gt, &est, distance, args.threshold.unwrap_or(default));
    if args.json {
        println!("{}", json(&scores)?);
    } else {
        print!("{}", mot::format_table(&scores));
    }
    Ok(())
}

/// `track eval-pose`.
pub fn eval_pose(args: &EvalPoseArgs) -> Result<()> {
    if args.protocol != "shelf" {
        return Err(Error::Config {
            path: "<command line>".into(),
            key: "--protocol".into(),
            message: format!("unknown protocol `{}` (known: shelf)", args.protocol),
        });
    }
    let gt = pose::read_poses(&args.gt)?;
    let est = pose::read_poses(&args.poses)?;
    let joints = match args.joints {
        JointsArg::Body25 => pose::JointSet::Body25,
        JointsArg::Coco17 => pose::JointSet::Coco17,
        JointsArg::Shelf15 => pose::JointSet::Shelf15,
    };
    let scores = pose::evaluate_shelf(&gt, &est, joints);
    if args.json {
        println!("{}", json(&scores)?);
    } else {
        print!("{}", pose::format_table(&scores));
    }
    Ok(())
}

/// `track convert`.
pub fn convert(args: &ConvertArgs) -> Result<()> {
    let cfg = Config::load(&args.config)?;
    let n = pipeline::convert(&cfg, &args.out)?;
    eprintln!("{}: {n} frames written", args.out.display());
    Ok(())
}

fn json<T: serde::Serialize>(v: &T) -> Result<String> {
    serde_json::to_string(v).map_err(|e| Error::Internal(format!("JSON encoding failed: {e}")))
}
