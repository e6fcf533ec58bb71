//! The `gyrofix` binary: a thin dispatcher over the library's subcommands.

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "gyrofix",
    version,
    about = "Gyro heading corrected against GPS (Griffiths 1994), re-emitted as NMEA"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the daemon.
    Run(gyrofix::cli::run::Args),
}

fn main() {
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Run(a) => gyrofix::cli::run::run(a),
    };
    if let Err(e) = r {
        eprintln!("gyrofix: {e}");
        std::process::exit(1);
    }
}
