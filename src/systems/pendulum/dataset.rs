//! Training sets for the perception network (§2.6, §2.14–2.16): labelled states, drawn
//! uniformly or by risk-driven rejection sampling, each rendered once so its pixel noise is
//! frozen with the set.
//!
//! On disk a set is `states.f64` (θ, ω pairs, little-endian f64) beside
//! `observations.f32` (360 little-endian f32 per state, the network's input order).

use std::path::Path;

use anyhow::{Context as _, ensure};
use rand::Rng;

use crate::risk::solution_io::{read_f64s, write_f64s};
use crate::systems::pendulum::dynamics::State;
use crate::systems::pendulum::render::{OBSERVATION_LEN, observe};

/// Largest |θ| of a training label: the failure threshold π/4.
pub const THETA_MAX: f64 = std::f64::consts::FRAC_PI_4;

/// States and their rendered observations.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// True (θ, ω) of each sample.
    pub states: Vec<State>,
    /// Its observation (360 values).
    pub observations: Vec<Vec<f32>>,
}

/// A uniform label: θ ~ U(−π/4, π/4), ω ~ U(−ω_max, ω_max).
pub fn uniform_state<R: Rng>(rng: &mut R, omega_max: f64) -> State {
    [
        rng.random_range(-THETA_MAX..THETA_MAX),
        rng.random_range(-omega_max..omega_max),
    ]
}

/// Renders every state once, with iid N(0, σ) pixel noise drawn from `rng` in order.
pub fn render<R: Rng>(states: Vec<State>, pixel_noise: f64, rng: &mut R) -> Dataset {
    let observations = states
        .iter()
        .map(|s| observe(s[0], s[1], pixel_noise, rng))
        .collect();
    Dataset {
        states,
        observations,
    }
}

/// Writes `dir/states.f64` and `dir/observations.f32`.
pub fn save(dir: &Path, data: &Dataset) -> anyhow::Result<()> {
    let states: Vec<f64> = data.states.iter().flatten().copied().collect();
    write_f64s(&dir.join("states.f64"), &states)?;
    let mut bytes = Vec::with_capacity(data.observations.len() * OBSERVATION_LEN * 4);
    for v in data.observations.iter().flatten() {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    let path = dir.join("observations.f32");
    std::fs::write(&path, bytes).with_context(|| format!("failed to write {}", path.display()))
}

/// Reads a set written by [`save`].
pub fn load(dir: &Path) -> anyhow::Result<Dataset> {
    let flat = read_f64s(&dir.join("states.f64"))?;
    ensure!(flat.len() % 2 == 0, "states.f64 holds (θ, ω) pairs");
    let states: Vec<State> = flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    let path = dir.join("observations.f32");
    let bytes =
        std::fs::read(&path).with_context(|| format!("failed to read {}", path.display()))?;
    ensure!(
        bytes.len() == states.len() * OBSERVATION_LEN * 4,
        "{} holds {} bytes, expected {} observations of {OBSERVATION_LEN} f32",
        path.display(),
        bytes.len(),
        states.len()
    );
    let observations = bytes
        .chunks_exact(OBSERVATION_LEN * 4)
        .map(|o| {
            o.chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
                .collect()
        })
        .collect();
    Ok(Dataset {
        states,
        observations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng as _;

    #[test]
    fn a_saved_set_loads_back_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let states = (0..7).map(|_| uniform_state(&mut rng, 1.0)).collect();
        let data = render(states, 0.5, &mut rng);
        assert!(
            data.states
                .iter()
                .all(|s| s[0].abs() <= THETA_MAX && s[1].abs() <= 1.0)
        );
        let dir = tempfile::tempdir().unwrap();
        save(dir.path(), &data).unwrap();
        assert_eq!(load(dir.path()).unwrap(), data);
        std::fs::write(dir.path().join("observations.f32"), [0u8; 12]).unwrap();
        let err = load(dir.path()).unwrap_err().to_string();
        assert!(err.contains("observations.f32"), "{err}");
    }
}
