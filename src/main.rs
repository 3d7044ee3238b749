//! The `aigd` binary: parse, dispatch, and map errors to exit codes (0 ok, 1 failure, 2 usage).

mod cli;
mod cmd;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    // clap exits with 2 on usage errors and 0 for --help / --version.
    let cli = cli::Cli::parse();
    let result = match &cli.command {
        cli::Command::Label(a) => cmd::label::run(a, cli.verbose),
        cli::Command::Synth(a) => cmd::synth::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
