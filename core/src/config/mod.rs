//! Configuration files: TOML read into typed structs that reject unknown
//! keys, with errors that name the file, line, column and key.

mod error;

pub use error::{ConfigError, load_toml_file, parse_toml_str};
