//! The runs of the kinds `pipe::stages` declares with `register_worker`, one file per kind
//! (as in `pipe::stages`); [`register_bodies`] is their one list.

pub mod daa;
pub mod demo;
pub mod pendulum;

use pipe::engine::StageRegistry;

/// Gives every worker kind of `registry` its run.
pub fn register_bodies(registry: &mut StageRegistry) {
    registry.register_body::<pipe::stages::demo::fit::Fit>(demo::fit::run);
    registry.register_body::<pipe::stages::pendulum::risk_function::RiskSurrogate>(
        pendulum::risk_surrogate::run,
    );
    registry.register_body::<pipe::stages::pendulum::train::Train>(pendulum::train::run);
    registry.register_body::<pipe::stages::pendulum::evaluate::Evaluate>(pendulum::evaluate::run);
    registry.register_body::<pipe::stages::daa::train::Train>(daa::train::run);
    registry.register_body::<pipe::stages::daa::error_model::ErrorModelFit>(daa::error_model::run);
    registry.register_body::<pipe::stages::daa::precision_recall::PrecisionRecall>(|s, ctx| {
        s.run_with(ctx, &daa::models::TorchModels)
    });
    registry.register_body::<pipe::stages::daa::simulate::Simulate>(|s, ctx| {
        s.run_with(ctx, &daa::models::TorchModels)
    });
    registry.register_body::<pipe::stages::daa::report::Report>(|s, ctx| {
        s.run_with(ctx, &daa::models::TorchModels)
    });
}
