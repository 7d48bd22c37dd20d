//! The straight-line encounter model of the closed loop (§5.1–5.3), the controller's input
//! read off an encounter (§5.5, dt = 0.1) and NMAC (§5.6).
//!
//! Headings here are counter-clockwise from +y (north), as in the authors' encounter code:
//! an aircraft with heading θ moves along (−sin θ, cos θ).

use nalgebra::{Rotation2, Vector2};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::systems::daa::mdp::State;

/// Samples per encounter (1-s steps).
pub const STEPS: usize = 50;
/// The sample (1-based) at the closest point of approach.
pub const CPA_SAMPLE: usize = 40;
/// Horizontal separation below which the aircraft are horizontally in conflict, m.
pub const HNMAC: f64 = 100.0;
/// Vertical separation below which they are vertically in conflict, m.
pub const VNMAC: f64 = 50.0;

/// The features of one encounter, in the authors' draw order (§5.1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Features {
    /// Ownship speed, m/s.
    pub v0: f64,
    /// Intruder speed, m/s.
    pub v1: f64,
    /// Horizontal miss distance, m.
    pub hmd: f64,
    /// Vertical miss distance (intruder above the ownship when positive), m.
    pub vmd: f64,
    /// Relative heading at the CPA, degrees.
    pub theta_cpa: f64,
}

/// The rotation and shift applied to an encounter (§5.3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// Counter-clockwise rotation, degrees.
    pub psi: f64,
    /// East shift, m.
    pub e: f64,
    /// North shift, m.
    pub n: f64,
    /// Up shift, m.
    pub u: f64,
}

/// One aircraft's nominal track: horizontal positions per sample, altitude, speed, heading.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Horizontal position (east, north) at each of the 50 samples.
    pub xy: Vec<Vector2<f64>>,
    /// Altitude (constant along the nominal track), m.
    pub z: f64,
    /// Speed, m/s.
    pub speed: f64,
    /// Heading, degrees counter-clockwise from north.
    pub heading: f64,
}

impl Track {
    /// The aircraft at sample `t` (0-based) with altitude `z` and vertical rate `dz`.
    pub fn at(&self, t: usize, z: f64, dz: f64) -> Aircraft {
        Aircraft {
            xy: self.xy[t],
            z,
            dz,
            speed: self.speed,
            heading: self.heading,
        }
    }
}

/// A placed encounter: the two nominal tracks.
#[derive(Clone, Debug, PartialEq)]
pub struct Encounter {
    /// The ownship.
    pub own: Track,
    /// The intruder.
    pub intruder: Track,
}

/// Draws the features of one encounter (§5.1).
pub fn sample_features<R: Rng>(rng: &mut R) -> Features {
    Features {
        v0: rng.random_range(45.0..55.0),
        v1: rng.random_range(45.0..55.0),
        hmd: rng.random_range(0.0..100.0),
        vmd: rng.random_range(-50.0..50.0),
        theta_cpa: rng.random_range(120.0..240.0),
    }
}

/// Draws a rotation and shift (§5.3).
pub fn sample_placement<R: Rng>(rng: &mut R) -> Placement {
    Placement {
        psi: rng.random_range(0.0..360.0),
        e: rng.random_range(-5000.0..5000.0),
        n: rng.random_range(-5000.0..5000.0),
        u: rng.random_range(-500.0..500.0),
    }
}

/// The draws of `count` encounters from one stream: all features first, then all
/// placements, as the authors draw them (§5.1, §5.3).
pub fn sample_draws<R: Rng>(rng: &mut R, count: usize) -> Vec<(Features, Placement)> {
    let features: Vec<Features> = (0..count).map(|_| sample_features(rng)).collect();
    features
        .into_iter()
        .map(|f| (f, sample_placement(rng)))
        .collect()
}

/// The placed encounters of `draws`.
pub fn placed(draws: &[(Features, Placement)]) -> Vec<Encounter> {
    draws.iter().map(|(f, p)| place(&nominal(f), p)).collect()
}

/// `count` placed encounters from one stream (see [`sample_draws`]).
pub fn sample_encounters<R: Rng>(rng: &mut R, count: usize) -> Vec<Encounter> {
    placed(&sample_draws(rng, count))
}

/// The direction of travel of heading `deg` (counter-clockwise from north).
pub fn direction(deg: f64) -> Vector2<f64> {
    let t = deg.to_radians();
    Vector2::new(-t.sin(), t.cos())
}

/// The tracks before placement (§5.2): ownship through the origin at the CPA moving north;
/// the intruder at hmd·û at the CPA moving along û (the authors' quirk: along the offset,
/// not its own heading).
pub fn nominal(f: &Features) -> Encounter {
    let u = direction(f.theta_cpa);
    let offsets = (1..=STEPS).map(|k| k as f64 - CPA_SAMPLE as f64);
    let own = offsets
        .clone()
        .map(|i| Vector2::new(0.0, i * f.v0))
        .collect();
    let intruder = offsets.map(|i| (f.hmd + i * f.v1) * u).collect();
    Encounter {
        own: Track {
            xy: own,
            z: 0.0,
            speed: f.v0,
            heading: 0.0,
        },
        intruder: Track {
            xy: intruder,
            z: f.vmd,
            speed: f.v1,
            heading: f.theta_cpa,
        },
    }
}

/// Rotates counter-clockwise by ψ and shifts (§5.3).
pub fn place(enc: &Encounter, p: &Placement) -> Encounter {
    let rot = Rotation2::new(p.psi.to_radians());
    let shift = Vector2::new(p.e, p.n);
    let move_track = |t: &Track| Track {
        xy: t.xy.iter().map(|x| rot * x + shift).collect(),
        z: t.z + p.u,
        speed: t.speed,
        heading: t.heading + p.psi,
    };
    Encounter {
        own: move_track(&enc.own),
        intruder: move_track(&enc.intruder),
    }
}

/// One aircraft at one step of the closed loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aircraft {
    /// Horizontal position (east, north).
    pub xy: Vector2<f64>,
    /// Altitude.
    pub z: f64,
    /// Vertical rate.
    pub dz: f64,
    /// Speed.
    pub speed: f64,
    /// Heading, degrees counter-clockwise from north.
    pub heading: f64,
}

/// τ from a horizontal range and its closure rate (§4.4, §5.5): 0 inside 100 m, +∞ when
/// the aircraft are not closing.
pub fn tau(r: f64, r_dot: f64) -> f64 {
    if r < HNMAC {
        0.0
    } else {
        let t = (r - HNMAC) / r_dot;
        if t < 0.0 { f64::INFINITY } else { t }
    }
}

/// The controller's state read off two aircraft (§5.5, dt = 0.1).
pub fn mdp_state(own: &Aircraft, intruder: &Aircraft, a_prev: f64) -> State {
    const DT: f64 = 0.1;
    let h = own.z - intruder.z;
    let dh = own.dz - intruder.dz;
    let r = (own.xy - intruder.xy).norm();
    let next = |a: &Aircraft| a.xy + DT * a.speed * direction(a.heading);
    let r_dot = (r - (next(own) - next(intruder)).norm()) / DT;
    [h, dh, a_prev, tau(r, r_dot)]
}

/// Whether any recorded step has both conflicts (§5.6).
pub fn is_nmac(own: &[Aircraft], intruder: &[Aircraft]) -> bool {
    own.iter()
        .zip(intruder)
        .any(|(o, i)| (o.xy - i.xy).norm() < HNMAC && (o.z - i.z).abs() < VNMAC)
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng as _;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    fn at(t: &Track, k: usize, z: f64) -> Aircraft {
        t.at(k - 1, z, 0.0)
    }

    #[test]
    fn features_stay_in_their_ranges_and_the_cpa_is_at_sample_40() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        for _ in 0..2000 {
            let f = sample_features(&mut rng);
            assert!((45.0..55.0).contains(&f.v0) && (45.0..55.0).contains(&f.v1));
            assert!((0.0..100.0).contains(&f.hmd) && (-50.0..50.0).contains(&f.vmd));
            assert!((120.0..240.0).contains(&f.theta_cpa));
            let e = nominal(&f);
            assert_eq!(e.own.xy.len(), STEPS);
            // At the CPA sample: ownship at the origin, intruder hmd away along û.
            assert!(e.own.xy[CPA_SAMPLE - 1].norm() < 1e-12);
            let sep = (e.intruder.xy[CPA_SAMPLE - 1] - e.own.xy[CPA_SAMPLE - 1]).norm();
            assert!((sep - f.hmd).abs() < 1e-9);
            // Every nominal encounter is an NMAC.
            let own: Vec<_> = (1..=STEPS).map(|k| at(&e.own, k, e.own.z)).collect();
            let intr: Vec<_> = (1..=STEPS)
                .map(|k| at(&e.intruder, k, e.intruder.z))
                .collect();
            assert!(is_nmac(&own, &intr));
            // Placement moves both aircraft rigidly.
            let p = sample_placement(&mut rng);
            let q = place(&e, &p);
            let d0 = (e.own.xy[0] - e.intruder.xy[0]).norm();
            let d1 = (q.own.xy[0] - q.intruder.xy[0]).norm();
            assert!((d0 - d1).abs() < 1e-6);
            assert!((q.own.heading - p.psi).abs() < 1e-12);
            assert!(((q.intruder.z - q.own.z) - f.vmd).abs() < 1e-9);
        }
    }

    /// §5.9's example encounter: range 3705 m and τ 37.2 at t = 1, 1961 m / 19.2 at t = 19,
    /// 509 m / 4.2 at t = 34, 81 m / 0 at t = 40, τ = ∞ after. Its features (v0 = 52.7,
    /// v1 = 54.2, θcpa = 230°, hmd = 81, vmd = −23.9) reproduce all four, placed anywhere.
    #[test]
    fn mdp_state_on_the_example_geometry() {
        let f = Features {
            v0: 52.7,
            v1: 54.2,
            hmd: 81.0,
            vmd: -23.9,
            theta_cpa: 230.0,
        };
        let placed = place(
            &nominal(&f),
            &Placement {
                psi: 77.0,
                e: 1234.0,
                n: -4321.0,
                u: 100.0,
            },
        );
        for (k, range, want_tau) in [
            (1, 3705.0, 37.2),
            (19, 1961.0, 19.2),
            (34, 509.0, 4.2),
            (40, 81.0, 0.0),
        ] {
            let own = at(&placed.own, k, placed.own.z);
            let intr = at(&placed.intruder, k, placed.intruder.z);
            let s = mdp_state(&own, &intr, 0.0);
            let r = (own.xy - intr.xy).norm();
            assert!((r - range).abs() < 1.0, "t={k}: range {r}");
            assert!((s[3] - want_tau).abs() < 0.06, "t={k}: τ {}", s[3]);
            assert!((s[0] - 23.9).abs() < 1e-9, "h = z_own − z_intr");
        }
        let own = at(&placed.own, 41, 0.0);
        let intr = at(&placed.intruder, 41, 0.0);
        assert_eq!(mdp_state(&own, &intr, 0.0)[3], f64::INFINITY);
    }
}
