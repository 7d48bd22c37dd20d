//! `pipe-torch`: everything of `pipe` that links libtorch (through `tch`), kept out of the
//! `pipe` binary so that planning, inspecting and cached runs never load it.
//!
//! | module | owns |
//! |---|---|
//! | [`learn`] | the models and training loops: detector, pendulum perception, surrogates, MLPs |
//! | [`kinds`] | the runs of the stage kinds `pipe` declares as worker kinds |
//!
//! The `pipe-worker` binary serves [`registry`]'s kinds to a planning `pipe`
//! ([`pipe::backends::worker`]).

pub mod allocator;
pub mod kinds;
pub mod learn;

use pipe::engine::StageRegistry;

/// Every kind `pipe` knows, with the worker kinds given their runs.
pub fn registry() -> StageRegistry {
    let mut r = pipe::stages::registry();
    kinds::register_bodies(&mut r);
    r
}
