//! Encounter geometries for DAA data (§4.2–§4.4): the FOV-uniform sampler that places the
//! intruder inside the camera's field of view, the state-uniform sampler that puts it on a
//! collision course (in view or not), and the design-time map from a geometry to the MDP's
//! (h, τ), which draws fresh speeds and a heading, so it is a random function.

use rand::Rng;
use serde::{Deserialize, Serialize};

/// One ownship/intruder geometry (ENU metres, headings in degrees clockwise from north).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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

/// The farthest forward distance of the FOV-uniform sampler (§4.2: z ~ U(20, 2000) m).
pub const FOV_MAX_DEPTH: f64 = 2000.0;
/// The nearest.
pub const FOV_MIN_DEPTH: f64 = 20.0;

/// Draws a geometry in the authors' order (§4.2).
pub fn sample_fov<R: Rng>(rng: &mut R) -> Geometry {
    sample_fov_to(rng, FOV_MAX_DEPTH)
}

/// Draws a geometry as [`sample_fov`] with the forward distance z ~ U(20, `max_depth`) m
/// (the same draws as `sample_fov` at 2000).
pub fn sample_fov_to<R: Rng>(rng: &mut R, max_depth: f64) -> Geometry {
    let e0 = rng.random_range(-5000.0..5000.0);
    let n0 = rng.random_range(-5000.0..5000.0);
    let u0 = rng.random_range(-500.0..500.0);
    let psi0: f64 = rng.random_range(0.0..360.0);
    let vang: f64 = rng.random_range(-25.0..25.0);
    let hang: f64 = rng.random_range(-38.0..38.0);
    let z: f64 = rng.random_range(FOV_MIN_DEPTH..max_depth);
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

/// The upper bound of the state-uniform sampler's relative heading: the authors wrote
/// `260·π/190` radians (≈ 246.3°) where 260° was meant (§4.3, §6.24); kept as written.
pub const STATE_THETA_MAX_DEG: f64 = 260.0 * 180.0 / 190.0;

/// Draws a geometry on a collision course with time to collision τ (§4.3, the error-model
/// fitting set): h ~ U(−300, 300), τ ~ U(0, 40), speeds ~ U(45, 55), relative heading
/// θ ~ U(100°, ≈246.3°), then the ownship as in §4.2 and the intruder heading. The intruder
/// may fall outside the field of view (the detection model's cone). The angles and forward
/// distance are those the camera sees.
pub fn sample_state_uniform<R: Rng>(rng: &mut R) -> Geometry {
    let h: f64 = rng.random_range(-300.0..300.0);
    let tau: f64 = rng.random_range(0.0..40.0);
    let v0: f64 = rng.random_range(45.0..55.0);
    let v1: f64 = rng.random_range(45.0..55.0);
    let theta = rng.random_range(100.0..STATE_THETA_MAX_DEG).to_radians();
    let e0 = rng.random_range(-5000.0..5000.0);
    let n0 = rng.random_range(-5000.0..5000.0);
    let u0 = rng.random_range(-500.0..500.0);
    let psi0: f64 = rng.random_range(0.0..360.0);
    let psi1 = rng.random_range(0.0..360.0);
    let a = tau * (v0 - v1 * theta.cos());
    let b = -tau * v1 * theta.sin();
    let c = (90.0 - psi0).to_radians();
    let (e1, n1, u1) = (
        e0 + a * c.cos() - b * c.sin(),
        n0 + a * c.sin() + b * c.cos(),
        u0 + h,
    );
    let p = psi0.to_radians();
    let (de, dn) = (e1 - e0, n1 - n0);
    let forward = dn * p.cos() + de * p.sin();
    let right = de * p.cos() - dn * p.sin();
    Geometry {
        e0,
        n0,
        u0,
        psi0,
        vang: h.atan2(forward).to_degrees(),
        hang: right.atan2(forward).to_degrees(),
        z: forward,
        e1,
        n1,
        u1,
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
    fn state_uniform_geometries_are_on_a_collision_course() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut outside = 0;
        for _ in 0..2000 {
            let g = sample_state_uniform(&mut rng);
            assert!((-300.0..300.0).contains(&(g.u1 - g.u0)));
            // The horizontal range is that of a straight closure over τ ≤ 40 s at ≤ 110 m/s.
            let r = (g.e1 - g.e0).hypot(g.n1 - g.n0);
            assert!(r <= 40.0 * 110.0);
            let p = crate::systems::daa::camera::project(
                nalgebra::Vector3::new(g.e0, g.n0, g.u0),
                g.psi0,
                nalgebra::Vector3::new(g.e1, g.n1, g.u1),
            );
            assert!((p.forward - g.z).abs() < 1e-6 * r.max(1.0));
            outside += usize::from(!p.in_view());
        }
        // Part of the set lies outside the field of view: the detection model's cone.
        assert!(outside > 100 && outside < 1900, "{outside} of 2000 outside");
        assert!((STATE_THETA_MAX_DEG - 246.315_789).abs() < 1e-5);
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
