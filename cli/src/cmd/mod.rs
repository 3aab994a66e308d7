//! One module per subcommand: each has a clap `Args` struct and a `run` function returning
//! `Result<(), CliError>`. The shared options, layouts, CSV input and
//! output live in the crate's other modules.

pub mod budget;
pub mod calibrate;
pub mod compensate;
pub mod layout;
pub mod merge;
pub mod montecarlo;
pub mod place;
pub mod simulate;
pub mod solve;
