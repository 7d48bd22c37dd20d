//! The exit codes of `pipe`, a documented contract for scripts and CI.

/// Every instance is cached or ran successfully (or the command did what it was asked).
pub const OK: u8 = 0;
/// A bug in pipe, or an error nobody classified.
pub const INTERNAL: u8 = 1;
/// The command line could not be parsed, or names something that does not exist.
pub const USAGE: u8 = 2;
/// The pipeline file could not be read or is not valid.
pub const INVALID_PIPELINE: u8 = 3;
/// At least one instance failed (independent instances still ran with `--keep-going`).
pub const STAGE_FAILED: u8 = 4;
/// The cache is unreadable, busy (gc during a run) or corrupt (`pipe cache verify`), or
/// lacks results a command needs from it alone (`pipe report`).
pub const CACHE: u8 = 5;
/// A remote cache could not be used: unreachable, access refused, read-only on push, or
/// it serves results that fail verification (`pipe cache push/pull/status`,
/// `pipe run --require-remote`).
pub const REMOTE: u8 = 6;
/// The run was stopped by SIGINT (Ctrl-C): what had finished is kept.
pub const INTERRUPTED: u8 = 130;
/// The run was stopped by SIGTERM: what had finished is kept.
pub const TERMINATED: u8 = 143;
