//! Encounter geometries for DAA data (§4.2, §4.4): the FOV-uniform sampler that places the
//! intruder inside the camera's field of view, and the design-time map from a geometry to
//! the MDP's (h, τ), which draws fresh speeds and a heading, so it is a random function.

use rand::Rng;
use serde::Serialize;

/// One ownship/intruder geometry (ENU metres, headings in degrees clockwise from north).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Geometry {
    /// Ownship east.
    pub e0: f64,
    /// Ownship north.
    pub n0: f64,
    /// Ownship up.
    pub u0: f64,
    /// Ownship heading.
    pub psi0: f64,
    /// Vertical angle of the intruder off the boresight, degrees.
    pub vang: f64,
    /// Horizontal angle, degrees.
    pub hang: f64,
    /// Forward distance along the boresight, m.
    pub z: f64,
    /// Intruder east.
    pub e1: f64,
    /// Intruder north.
    pub n1: f64,
    /// Intruder up.
    pub u1: f64,
    /// Intruder heading.
    pub psi1: f64,
}

/// Draws a geometry in the authors' order (§4.2).
pub fn sample_fov<R: Rng>(rng: &mut R) -> Geometry {
    let e0 = rng.random_range(-5000.0..5000.0);
    let n0 = rng.random_range(-5000.0..5000.0);
    let u0 = rng.random_range(-500.0..500.0);
    let psi0: f64 = rng.random_range(0.0..360.0);
    let vang: f64 = rng.random_range(-25.0..25.0);
    let hang: f64 = rng.random_range(-38.0..38.0);
    let z: f64 = rng.random_range(20.0..2000.0);
    let psi1 = rng.random_range(0.0..360.0);
    let range = z / hang.to_radians().cos();
    let bearing = (psi0 + hang).to_radians();
    Geometry {
        e0,
        n0,
        u0,
        psi0,
        vang,
        hang,
        z,
        e1: e0 + range * bearing.sin(),
        n1: n0 + range * bearing.cos(),
        u1: u0 + z * vang.to_radians().tan(),
        psi1,
    }
}

/// (h, τ) of a geometry at design time (§4.4): h = u0 − u1; speeds v0, v1 ~ U(45, 55) and
/// heading θ ~ U(120°, 240°) drawn afresh; τ from a head-on-ish closure over 1 s (0 inside
/// 100 m, +∞ when opening).
pub fn h_tau<R: Rng>(g: &Geometry, rng: &mut R) -> (f64, f64) {
    let h = g.u0 - g.u1;
    let v0: f64 = rng.random_range(45.0..55.0);
    let v1: f64 = rng.random_range(45.0..55.0);
    let theta = rng.random_range(120.0f64..240.0).to_radians();
    let r = (g.e1 - g.e0).hypot(g.n1 - g.n0);
    let u = (-theta.sin(), theta.cos());
    let intruder = ((v1 - r) * u.0, (v1 - r) * u.1);
    let own = (0.0, v0);
    let rdot = r - (own.0 - intruder.0).hypot(own.1 - intruder.1);
    let tau = if r < 100.0 {
        0.0
    } else {
        let t = (r - 100.0) / rdot;
        if t < 0.0 { f64::INFINITY } else { t }
    };
    (h, tau)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng as _;

    #[test]
    fn fov_geometries_put_the_intruder_in_view() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..1000 {
            let g = sample_fov(&mut rng);
            let r = (g.e1 - g.e0).hypot(g.n1 - g.n0);
            assert!((r * g.hang.to_radians().cos() - g.z).abs() < 1e-6);
            let (h, tau) = h_tau(&g, &mut rng);
            assert!((h + g.z * g.vang.to_radians().tan()).abs() < 1e-9);
            assert!(tau >= 0.0);
        }
    }

    #[test]
    fn close_intruders_have_tau_zero() {
        let g = Geometry {
            e0: 0.0,
            n0: 0.0,
            u0: 0.0,
            psi0: 0.0,
            vang: 0.0,
            hang: 0.0,
            z: 50.0,
            e1: 0.0,
            n1: 50.0,
            u1: 0.0,
            psi1: 0.0,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        assert_eq!(h_tau(&g, &mut rng).1, 0.0);
    }
}
