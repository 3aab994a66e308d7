//! One module per subcommand: each has a clap `Args` struct and a `run` function returning
//! `Result<(), CliError>`. Shared options and I/O live in [`crate::io`].

pub mod budget;
pub mod compensate;
pub mod layout;
pub mod reproduce;
pub mod simulate;
pub mod solve;
