//! The command line's subcommands, each an `Args` struct and a `run` function, so that the binary
//! only dispatches.

pub mod simulate;
