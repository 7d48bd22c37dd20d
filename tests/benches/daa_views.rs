//! The views the DAA benches render: an intruder at ranges from 300 m to ≈ 2 km, headings
//! all round, the ownship's height varied.

use nalgebra::Vector3;
use pipe::systems::daa::render::{Intruder, View};

/// `frames` views of an intruder at ranges from 300 m, headings and heights varied.
pub(crate) fn views(frames: u32) -> Vec<View> {
    (0..frames)
        .map(|k| {
            let h = f64::from(k) * 1.7;
            let own = Vector3::new(
                f64::from(k) * 37.0,
                -f64::from(k) * 11.0,
                f64::from(k % 9) * 50.0 - 200.0,
            );
            let range = 300.0 + f64::from(k) * 9.0;
            View {
                own,
                heading_deg: h,
                intruder: Some(Intruder {
                    position: own
                        + Vector3::new(
                            h.to_radians().sin() * range,
                            h.to_radians().cos() * range,
                            f64::from(k % 7) * 20.0 - 60.0,
                        ),
                    heading_deg: f64::from(k) * 13.0,
                    shades: [0.78, 0.22, 0.55],
                }),
            }
        })
        .collect()
}
