//! The `pipe` binary: parse arguments, set up logging, run, map the result to an exit code.

use std::process::ExitCode;

use clap::Parser as _;

fn main() -> ExitCode {
    let cli = pipe::cli::Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_env("PIPE_LOG"))
        .with_writer(std::io::stderr)
        .init();
    match pipe::cli::run(cli) {
        Ok(()) => ExitCode::from(pipe::cli::exit_code::OK),
        Err(e) => {
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr(), "{e}");
            ExitCode::from(e.exit_code())
        }
    }
}
