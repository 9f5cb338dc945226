//! The `stride` command line.
//!
//! Exit status: 0 on success, 1 when a run failed (fault, safe mode), 2 on bad input.

mod commands;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "stride", version, about = "stride: legged-robot locomotion control")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Robot definitions.
    #[command(subcommand)]
    Robot(commands::robot::RobotCommand),
}

/// What a command failed with, and so the exit status.
#[derive(Debug)]
pub enum Failure {
    /// The input was wrong (exit 2).
    BadInput(String),
    /// The command ran and failed (exit 1).
    Failed(String),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Robot(cmd) => commands::robot::run(cmd),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::BadInput(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
        Err(Failure::Failed(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(1)
        }
    }
}
