//! The command line: one module per subcommand, each with a clap `Args` and a `run` function;
//! `main.rs` only dispatches.

pub mod run;
