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
    /// Validate configs without running them.
    Check {
        #[arg(required = true)]
        configs: Vec<std::path::PathBuf>,
        /// Override a key: KEY=VALUE (VALUE is a TOML value). Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
    },
    /// List the plug-ins found (config dirs, STRIDE_PLUGIN_PATH, the stride binary's directory).
    Plugins {
        /// Extra directories to search first.
        #[arg(long = "path")]
        paths: Vec<std::path::PathBuf>,
    },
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
        Command::Check { configs, overrides } => commands::check::run(&configs, &overrides),
        Command::Plugins { paths } => commands::plugins::run(&paths),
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
