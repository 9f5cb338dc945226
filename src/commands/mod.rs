//! One module per `stride` subcommand.

pub mod robot;
