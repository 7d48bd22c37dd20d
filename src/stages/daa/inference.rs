//! The trained detector as the stages that run it see it (`daa.precision_recall`,
//! `daa.simulate`, `daa.report`): a forward pass from frames to output maps. The forward
//! pass is libtorch's, so these kinds run in `pipe-worker`, which passes them its [`Models`];
//! everything around it (rendering, decoding, the closed loop, the tables) is here.

use std::path::Path;

use crate::stages::daa::train::Device;

/// A trained detector's forward pass.
pub trait OutputMaps {
    /// One flat `[4, rows, cols]` output map per frame of `height × width` pixels.
    fn output_maps(
        &self,
        frames: &[Vec<f32>],
        height: i64,
        width: i64,
    ) -> anyhow::Result<Vec<Vec<f32>>>;
}

/// Where the stages that infer get a detector from.
pub trait Models: Sync {
    /// The detector saved at `file` (a `daa.train` result's `model.safetensors`), on
    /// `device`, computing with `threads` CPU threads.
    fn load(
        &self,
        file: &Path,
        device: Device,
        threads: usize,
    ) -> anyhow::Result<Box<dyn OutputMaps>>;
}
