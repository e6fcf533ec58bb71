//! `gyrofix man` and `gyrofix completions`: the man pages and shell completions, generated from
//! the command-line definition itself so they can never disagree with `--help`.

use clap::CommandFactory;
use std::path::PathBuf;

/// Write the man pages (gyrofix.1 and `gyrofix-<command>.1`) into a directory.
#[derive(clap::Args, Debug)]
pub struct ManArgs {
    /// Directory to write the pages into (created if missing).
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
}

/// Print a shell completion script to stdout.
#[derive(clap::Args, Debug)]
pub struct CompletionsArgs {
    /// bash, zsh, fish, elvish or powershell.
    pub shell: clap_complete::Shell,
}

pub fn run_man<C: CommandFactory>(args: &ManArgs) -> Result<(), String> {
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let cmd = C::command();
    clap_mangen::generate_to(cmd, &args.out).map_err(|e| format!("{}: {e}", args.out.display()))
}

pub fn run_completions<C: CommandFactory>(args: &CompletionsArgs) -> Result<(), String> {
    let mut cmd = C::command();
    // Into a buffer, then written fallibly: `generate` panics when its writer fails, and
    // `gyrofix completions bash | head -1` or a full disk must not panic.
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, "gyrofix", &mut script);
    super::print(&script)
}
