//! The `gyrofix` binary: a thin dispatcher over the library's subcommands.

use clap::{Parser, Subcommand};
use gyrofix::cli;

/// Corrects a ship's gyrocompass heading against a multi-antenna GPS (Griffiths 1994) and
/// re-emits it as NMEA for the ADCP.
///
/// The daemon (`gyrofix run`, normally the systemd service gyrofix.service) reads the gyro and
/// the GPS attitude receiver on serial lines, writes the corrected heading to the outputs of
/// /etc/gyrofix/gyrofix.toml, and keeps raw logs of both lines in /var/log/gyrofix. The other
/// commands check a configuration, ask the running daemon, and post-process the raw logs.
#[derive(Parser, Debug)]
#[command(
    name = "gyrofix",
    version,
    about,
    propagate_version = true,
    after_help = "Typical use:\n  \
        gyrofix check-config /etc/gyrofix/gyrofix.toml   validate an edited configuration\n  \
        systemctl restart gyrofix                        apply it\n  \
        gyrofix status                                   what the daemon is doing now\n  \
        gyrofix replay --gyro G.log --attitude A.log     CSV of the corrected heading from raw logs\n  \
        gyrofix fit --gyro G*.log --attitude A*.log      the error model per day\n\n\
        Each command has its own --help and man page (man gyrofix-run)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    Run(cli::run::Args),
    Replay(cli::replay::ReplayArgs),
    Fit(cli::fit::FitArgs),
    CheckConfig(cli::check_config::CheckConfigArgs),
    Simulate(cli::simulate::SimulateArgs),
    /// The whole pipeline on simulated instruments, scored against the simulator's truth.
    Demo(cli::demo::DemoArgs),
    /// Figures (SVG) and an index.html from logs: the paper's Fig. 4, Fig. 6 and Table 2.
    ///
    /// With several gyros and receivers (--gyro NAME=FILE ...), the rows drawn are the
    /// output's (the gyro it follows, as replay's), the steps, daily fits and counts those of
    /// the primary pair (the first gyro with the first receiver).
    Report(cli::report::ReportArgs),
    Status(cli::status::StatusArgs),
    /// Write the man pages.
    #[command(hide = true)]
    Man(cli::man::ManArgs),
    /// Print a shell completion script.
    Completions(cli::man::CompletionsArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run(a) => cli::run::run(a.clone()),
        Command::Replay(a) => cli::replay::run(a),
        Command::Fit(a) => cli::fit::run(a),
        Command::CheckConfig(a) => cli::check_config::run(a),
        Command::Simulate(a) => cli::simulate::run(a),
        Command::Demo(a) => cli::demo::run(a),
        Command::Report(a) => cli::report::run(a),
        Command::Status(a) => cli::status::run(a),
        Command::Man(a) => cli::man::run_man::<Cli>(a),
        Command::Completions(a) => cli::man::run_completions::<Cli>(a),
    };
    if let Err(e) = result {
        // Not eprintln!, which panics when stderr itself cannot be written (a full disk): the
        // exit status still says it failed.
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), "gyrofix: {e}");
        std::process::exit(1);
    }
}
