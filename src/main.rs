//! The `track` binary: parse the command line, run, print the error chain
//! once, and pick the exit code (0 ok, 2 bad input or config, 1 internal).

mod cli;

use clap::Parser;
use cli::args::{Cli, Command};
use cli::commands;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.command.is_none() && cli.run.config.is_none() {
        // Not an error of any file: a first try without arguments.
        eprintln!("error: {}", commands::NO_CONFIG);
        return ExitCode::from(2);
    }
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

fn dispatch(cli: Cli) -> track::Result<()> {
    match cli.command {
        Some(Command::Run(args)) => commands::run(&args),
        None => commands::run(&cli.run),
        Some(Command::Eval(args)) => commands::eval(&args),
        Some(Command::EvalPose(args)) => commands::eval_pose(&args),
        Some(Command::Convert(args)) => commands::convert(&args),
        Some(Command::Simulate(args)) => commands::simulate(&args),
        Some(Command::Demo(args)) => commands::demo(&args),
        Some(Command::Stream(args)) => commands::stream(&args),
        Some(Command::Plot(args)) => commands::plot(&args),
        Some(Command::Cameras(args)) => commands::cameras(&args),
    }
}
