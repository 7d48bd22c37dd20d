//! The `pipe` binary: parse arguments, set up logging, run, map the result to an exit code.
//! (`pipe __watchdog` is the watchdog of its stage processes: `process::watchdog`.)

use std::process::ExitCode;

use clap::Parser as _;

fn main() -> ExitCode {
    use pipe::process::watchdog;
    if std::env::args_os()
        .nth(1)
        .is_some_and(|a| a == watchdog::ARG)
    {
        watchdog::serve();
        return ExitCode::from(pipe::cli::exit_code::OK);
    }
    if let Ok(exe) = std::env::current_exe() {
        watchdog::enable(exe);
    }
    let cli = pipe::cli::Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_env("PIPE_LOG"))
        .with_writer(std::io::stderr)
        .init();
    match pipe::cli::run(cli) {
        Ok(()) => ExitCode::from(pipe::cli::exit_code::OK),
        Err(e) => {
            use std::io::Write as _;
            let _ = writeln!(
                std::io::stderr(),
                "{}",
                pipe::process::secrets::redact(&e.to_string())
            );
            ExitCode::from(e.exit_code())
        }
    }
}
