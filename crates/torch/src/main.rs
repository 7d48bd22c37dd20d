//! `pipe-worker serve --cache DIR`: runs the instances a planning `pipe` hands it, one at a
//! time, until its stdin closes (see `pipe::backends::worker`). Not meant to be started by
//! hand.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    pipe_torch::allocator::tune();
    pipe::engine::isa_pin::declare(pipe::engine::isa_pin::observed(env!(
        "PIPE_LIBTORCH_VERSION"
    )));
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cache = match args.as_slice() {
        [serve, flag, dir] if serve == "serve" && flag == "--cache" => PathBuf::from(dir),
        _ => {
            let _ = writeln!(
                std::io::stderr(),
                "usage: pipe-worker serve --cache DIR\n\
                 (started by `pipe run`; it reads instance requests on stdin)"
            );
            return ExitCode::from(2);
        }
    };
    match pipe::backends::worker::serve(&pipe_torch::registry(), &cache) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "pipe-worker: {e:#}");
            ExitCode::from(1)
        }
    }
}
