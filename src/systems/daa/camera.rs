//! The camera of the DAA data (§4.5): a pinhole looking along the ownship's heading with
//! pitch, roll, offset and tilt 0, hfov 80°, vfov 49.5°, on a 1920 × 1056 full-resolution
//! image; and the intruder's bounding-box label (width 17000/ρ px, height 3w/8).
//!
//! Positions are ENU metres and headings degrees clockwise from north (X-Plane's
//! convention). The closed loop's encounter headings are counter-clockwise from north, so it
//! passes ψ0 = −θ_own (`bb_center` in the authors' simulation).

use nalgebra::{Rotation3, Vector3};

/// Full-resolution image width, pixels.
pub const WIDTH: f64 = 1920.0;
/// Full-resolution image height, pixels (1080 with 12 rows cropped at the top and bottom).
pub const HEIGHT: f64 = 1056.0;
/// Half the horizontal field of view, degrees.
pub const HALF_HFOV_DEG: f64 = 40.0;
/// Half the vertical field of view, degrees.
pub const HALF_VFOV_DEG: f64 = 24.75;
/// Box width × slant range, pixel metres.
pub const BOX_WIDTH_RANGE: f64 = 17_000.0;

/// Where the intruder appears, in full-resolution pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Distance along the boresight, m (negative: behind the camera).
    pub forward: f64,
    /// Normalised image coordinates: −1..1 across the field of view.
    pub xn: f64,
    /// Normalised, positive up.
    pub yn: f64,
    /// Box centre, pixels from the left.
    pub xc: f64,
    /// Box centre, pixels from the top.
    pub yc: f64,
    /// Slant range, m.
    pub range: f64,
    /// Box width, pixels.
    pub width: f64,
    /// Box height, pixels.
    pub height: f64,
}

impl Projection {
    /// Whether the box centre is in front of the camera and inside the image.
    pub fn in_view(&self) -> bool {
        self.forward > 0.0 && self.xn.abs() <= 1.0 && self.yn.abs() <= 1.0
    }
}

/// The ray through one pixel centre of a level camera (pitch and roll 0), in the camera's
/// own terms: independent of where the camera is and where it looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelRay {
    /// Unit direction: forward component.
    pub forward: f64,
    /// Unit direction: rightward component.
    pub right: f64,
    /// Unit direction: upward component.
    pub up: f64,
    /// Elevation above the horizontal, degrees.
    pub elevation_deg: f64,
    /// Azimuth to the right of the heading, degrees.
    pub azimuth_deg: f64,
    /// √max(−up, 10⁻³): how the ground footprint of a downward ray stretches with its
    /// slant (kept per ray so a frame does not take the root per pixel).
    pub sqrt_down: f64,
}

/// The rays of every pixel centre of a `w × h` image, row-major.
pub fn pixel_rays(w: usize, h: usize) -> Vec<PixelRay> {
    let (ax, ay) = (
        HALF_HFOV_DEG.to_radians().tan(),
        HALF_VFOV_DEG.to_radians().tan(),
    );
    let mut out = Vec::with_capacity(w * h);
    for j in 0..h {
        let yn = 1.0 - 2.0 * (j as f64 + 0.5) / h as f64;
        for i in 0..w {
            let xn = 2.0 * (i as f64 + 0.5) / w as f64 - 1.0;
            let v = Vector3::new(1.0, xn * ax, yn * ay);
            let n = v.norm();
            out.push(PixelRay {
                forward: v.x / n,
                right: v.y / n,
                up: v.z / n,
                elevation_deg: (v.z / n).asin().to_degrees(),
                azimuth_deg: v.y.atan2(v.x).to_degrees(),
                sqrt_down: (-(v.z / n)).max(1e-3).sqrt(),
            });
        }
    }
    out
}

/// The camera frame of an ownship at heading `psi0_deg`: x forward, y left, z up.
pub fn camera_rotation(psi0_deg: f64) -> Rotation3<f64> {
    // In (north, west, up) a clockwise heading ψ0 is a turn by +ψ0 about up: the spec's
    // f = x cos ψ0 − y sin ψ0 (forward) and x sin ψ0 + y cos ψ0 (left).
    Rotation3::from_axis_angle(&Vector3::z_axis(), psi0_deg.to_radians())
}

/// Projects the intruder at ENU `intruder` seen from the ownship at ENU `own` with heading
/// `psi0_deg` (§4.5).
pub fn project(own: Vector3<f64>, psi0_deg: f64, intruder: Vector3<f64>) -> Projection {
    let d = intruder - own;
    // x = n1 − n0, y = −(e1 − e0), z = u1 − u0 (north, west, up).
    let nwu = Vector3::new(d.y, -d.x, d.z);
    let cam = camera_rotation(psi0_deg) * nwu;
    let (forward, left, up) = (cam.x, cam.y, cam.z);
    let right = -left;
    let xn = right / (forward * HALF_HFOV_DEG.to_radians().tan());
    let yn = up / (forward * HALF_VFOV_DEG.to_radians().tan());
    let range = nwu.norm();
    let width = BOX_WIDTH_RANGE / range;
    Projection {
        forward,
        xn,
        yn,
        xc: (xn + 1.0) / 2.0 * WIDTH,
        yc: (1.0 - (yn + 1.0) / 2.0) * HEIGHT,
        range,
        width,
        height: 3.0 * width / 8.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// §4.5 written out as the spec gives it, for comparison.
    fn spec(e0: f64, n0: f64, u0: f64, psi0: f64, e1: f64, n1: f64, u1: f64) -> (f64, f64, f64) {
        let (x, y, z) = (n1 - n0, -(e1 - e0), u1 - u0);
        let p = psi0.to_radians();
        let f = x * p.cos() - y * p.sin();
        let q = -(x * p.sin() + y * p.cos());
        let xn = q / (f * 40f64.to_radians().tan());
        let yn = z / (f * 24.75f64.to_radians().tan());
        let rho = (x * x + y * y + z * z).sqrt();
        (
            (xn + 1.0) / 2.0 * 1920.0,
            (1.0 - (yn + 1.0) / 2.0) * 1056.0,
            17000.0 / rho,
        )
    }

    #[test]
    fn projection_and_box_follow_the_spec_formulas() {
        let cases = [
            (0.0, 0.0, 0.0, 0.0, 0.0, 1000.0, 0.0),
            (100.0, -50.0, 20.0, 90.0, 900.0, 100.0, 60.0),
            (-3000.0, 4000.0, -200.0, 217.5, -3400.0, 3500.0, -150.0),
            (10.0, 10.0, 0.0, 359.0, 30.0, 510.0, -80.0),
        ];
        for (e0, n0, u0, psi0, e1, n1, u1) in cases {
            let p = project(Vector3::new(e0, n0, u0), psi0, Vector3::new(e1, n1, u1));
            let (xc, yc, w) = spec(e0, n0, u0, psi0, e1, n1, u1);
            assert!((p.xc - xc).abs() < 1e-9, "xc {} vs {xc}", p.xc);
            assert!((p.yc - yc).abs() < 1e-9, "yc {} vs {yc}", p.yc);
            assert!((p.width - w).abs() < 1e-12);
            assert!((p.height - 3.0 * w / 8.0).abs() < 1e-12);
        }
    }

    #[test]
    fn a_target_dead_ahead_is_centred_and_one_to_the_right_is_right() {
        // Heading east (90°): a target 1 km east is at the image centre.
        let own = Vector3::new(0.0, 0.0, 0.0);
        let p = project(own, 90.0, Vector3::new(1000.0, 0.0, 0.0));
        assert!((p.xc - 960.0).abs() < 1e-9 && (p.yc - 528.0).abs() < 1e-9);
        assert!((p.width - 17.0).abs() < 1e-12);
        // South of an east-heading camera is to its right; above is up.
        let p = project(own, 90.0, Vector3::new(1000.0, -100.0, 50.0));
        assert!(p.xc > 960.0 && p.yc < 528.0 && p.in_view());
        // At the edge of the horizontal field of view.
        let edge = 1000.0 * 40f64.to_radians().tan();
        let p = project(own, 0.0, Vector3::new(edge, 1000.0, 0.0));
        assert!((p.xc - 1920.0).abs() < 1e-6);
        // Behind the camera.
        assert!(!project(own, 0.0, Vector3::new(0.0, -1000.0, 0.0)).in_view());
    }
}
