//! libtorch's detector behind `pipe::stages::daa::inference`, for the kinds that infer.

use std::path::Path;

use pipe::stages::daa::inference::{Models, OutputMaps};
use pipe::stages::daa::train::Device;

use crate::kinds::daa::train::device;
use crate::learn::detector::Detector;
use crate::learn::threads::use_threads;

/// Loads `daa.train` results as libtorch detectors.
pub struct TorchModels;

impl Models for TorchModels {
    fn load(
        &self,
        file: &Path,
        device_wanted: Device,
        threads: usize,
    ) -> anyhow::Result<Box<dyn OutputMaps>> {
        use_threads(threads);
        Ok(Box::new(Detector::load(file, device(device_wanted)?)?))
    }
}

impl OutputMaps for Detector {
    fn output_maps(
        &self,
        frames: &[Vec<f32>],
        height: i64,
        width: i64,
    ) -> anyhow::Result<Vec<Vec<f32>>> {
        Detector::output_maps(self, frames, height, width)
    }
}
