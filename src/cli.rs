//! Command-line arguments (clap). The core never sees these types: `main`
//! turns them into library calls.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Multi-camera 3D person tracking: 2D detections from calibrated cameras in,
/// 3D trajectories (and 3D poses) out, online.
///
/// Run a sequence with `track --config configs/cmc1.toml` (the same as
/// `track run --config ...`); score it with `track eval`.
#[derive(Debug, Parser)]
#[command(name = "track", version, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// What to do; without a subcommand, `run`.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Arguments of `run`, when no subcommand is given.
    #[command(flatten)]
    pub run: RunArgs,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Track a whole sequence described by a config file and write the outputs.
    Run(RunArgs),
    /// Score 3D tracks against ground truth: CLEAR MOT, IDF1, OSPA(2).
    Eval(EvalArgs),
    /// Score 3D poses against ground truth: PCP per actor and limb, MPJPE.
    EvalPose(EvalPoseArgs),
    /// Convert a config's detections (any format) to native JSON Lines.
    Convert(ConvertArgs),
}

/// `track run`.
#[derive(Debug, Args, Default)]
pub struct RunArgs {
    /// Config file (TOML): cameras, detections, outputs, tracker parameters.
    /// Relative paths inside it resolve against its folder.
    #[arg(short, long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Print a machine-readable summary (one JSON object) to stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress bar and no summary line on stderr.
    #[arg(short, long)]
    pub quiet: bool,
    /// Override a config value: `--set tracker.tau_c=10` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Override the tracks output file of the config.
    #[arg(long, value_name = "FILE")]
    pub tracks: Option<PathBuf>,
    /// Override the poses output file of the config.
    #[arg(long, value_name = "FILE")]
    pub poses: Option<PathBuf>,
}

/// Distance of the MOT evaluation.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq)]
pub enum DistanceArg {
    /// 0.5 * (1 - GIoU) of the 3D boxes centre +- half extents (default threshold 0.5).
    Giou,
    /// Euclidean floor distance of the centres in metres (default threshold 1.0).
    Ground,
}

/// `track eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Ground truth in the MOT world layout
    /// (`frame id -1 -1 -1 -1 -1 x y z half_x half_y half_z`).
    #[arg(long, value_name = "FILE")]
    pub gt: PathBuf,
    /// Estimated tracks: our `tracks.csv` or the MOT world layout.
    #[arg(long, value_name = "FILE")]
    pub tracks: PathBuf,
    /// Pairwise distance.
    #[arg(long, value_enum, default_value = "giou")]
    pub distance: DistanceArg,
    /// Pairs farther than this never match (default: 0.5 for giou, 1.0 for ground).
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Joint convention of estimated poses.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq)]
pub enum JointsArg {
    /// OpenPose BODY_25 (neck and head top synthesised).
    Body25,
    /// COCO-17 (neck and head top synthesised).
    Coco17,
    /// The 15 Shelf joints, in the ground truth's order.
    Shelf15,
}

/// `track eval-pose`.
#[derive(Debug, Args)]
pub struct EvalPoseArgs {
    /// Ground truth `frame,actor,joint,name,x,y,z`.
    #[arg(long, value_name = "FILE")]
    pub gt: PathBuf,
    /// Estimated poses `frame,id,joint,x,y,z[,observed]`.
    #[arg(long, value_name = "FILE")]
    pub poses: PathBuf,
    /// Evaluation protocol (only `shelf`: actors 0-2, PCP with half-limb threshold).
    #[arg(long, default_value = "shelf")]
    pub protocol: String,
    /// Joint convention of the estimates.
    #[arg(long, value_enum, default_value = "body25")]
    pub joints: JointsArg,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// `track convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Config whose `[cameras]` and `[detections]` are read.
    #[arg(short, long, value_name = "FILE")]
    pub config: PathBuf,
    /// Output JSON Lines file (written atomically).
    #[arg(short, long, value_name = "FILE")]
    pub out: PathBuf,
}
