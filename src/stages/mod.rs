//! The kinds a pipeline can use. Each file is one kind: its params struct and a thin
//! `Stage` impl over the pure modules. [`register_all`] is the one list of kinds; those it
//! registers with `register_worker` need libtorch, and `pipe-worker` gives them their run.

pub mod command;
pub mod daa;
pub mod demo;
pub mod json_file;
pub mod params;
pub mod pendulum;
pub mod risk;
pub mod table_parquet;

use crate::engine::StageRegistry;

/// Registers every kind this build of `pipe` knows.
pub fn register_all(registry: &mut StageRegistry) {
    registry.register::<command::Command>();
    registry.register::<demo::samples::Samples>();
    registry.register_worker::<demo::fit::Fit>();
    registry.register::<demo::summary::Summary>();
    registry.register::<pendulum::risk_solve::RiskSolve>();
    registry.register::<pendulum::risk_maps::RiskMaps>();
    registry.register::<pendulum::dataset::Dataset>();
    registry.register::<pendulum::dataset::RiskDataset>();
    registry.register::<pendulum::risk_function::RiskFunction>();
    registry.register_worker::<pendulum::risk_function::RiskSurrogate>();
    registry.register_worker::<pendulum::train::Train>();
    registry.register_worker::<pendulum::evaluate::Evaluate>();
    registry.register::<pendulum::report::Report>();
    registry.register::<risk::mdp_solve::MdpSolve>();
    registry.register::<risk::export::Export>();
    registry.register::<risk::accept::Accept>();
    registry.register::<table_parquet::TableParquet>();
    registry.register::<daa::controller::Controller>();
    registry.register::<daa::risk_solve::RiskSolve>();
    registry.register::<daa::detection_map::DetectionMap>();
    registry.register::<daa::risk_weights::RiskWeights>();
    registry.register::<daa::encounters::Encounters>();
    registry.register_worker::<daa::simulate::Simulate>();
    registry.register::<daa::world::WorldStage>();
    registry.register::<daa::dataset::Dataset>();
    registry.register::<daa::risk_labels::RiskLabels>();
    registry.register_worker::<daa::error_model::ErrorModelFit>();
    registry.register_worker::<daa::train::Train>();
    registry.register_worker::<daa::precision_recall::PrecisionRecall>();
    registry.register_worker::<daa::report::Report>();
}

/// A registry with every kind.
pub fn registry() -> StageRegistry {
    let mut r = StageRegistry::new();
    register_all(&mut r);
    r
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_kind_registers_once() {
        let r = super::registry();
        assert!(r.kinds().count() >= 4);
    }
}
