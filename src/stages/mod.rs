//! The kinds a pipeline can use. Each file is one kind: its params struct and a thin
//! `Stage` impl over the pure modules. [`register_all`] is the one list of kinds.

pub mod command;
pub mod demo;

use crate::engine::StageRegistry;

/// Registers every kind this build of `pipe` knows.
pub fn register_all(registry: &mut StageRegistry) {
    registry.register::<command::Command>();
    registry.register::<demo::samples::Samples>();
    registry.register::<demo::fit::Fit>();
    registry.register::<demo::summary::Summary>();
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
