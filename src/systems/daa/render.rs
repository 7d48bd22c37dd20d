//! The synthetic DAA camera (`daa-perception.md` §2): the §4.5 pinhole at the world's
//! resolution over a curved-earth horizon, terrain, haze, sky and clouds, with the intruder
//! drawn as four boxes by area-conserving sub-pixel splatting; stored as 8 bits (the
//! sensor's noise is added by [`sensor`](crate::systems::daa::sensor)). A render is a pure
//! function of the world and the geometry.

use nalgebra::Vector3;

use crate::systems::daa::camera::{self, HALF_HFOV_DEG, PixelRay};
use crate::systems::daa::world::{World, WorldParams, cloud_row, floor};

/// Earth radius for the horizon, m.
const EARTH_RADIUS: f64 = 6_371_000.0;

/// The intruder as drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intruder {
    /// ENU position of its centre, m.
    pub position: Vector3<f64>,
    /// Heading, degrees clockwise from north.
    pub heading_deg: f64,
    /// Brightness of its top, bottom and side faces (after per-image jitter).
    pub shades: [f64; 3],
}

/// What the camera sees from where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// The ownship's ENU position, m.
    pub own: Vector3<f64>,
    /// Its heading, degrees clockwise from north.
    pub heading_deg: f64,
    /// The intruder, if any.
    pub intruder: Option<Intruder>,
}

/// (centre in the body frame: forward, left, up; half extents) of the four boxes, m: fuselage,
/// wing (14.9 m span), horizontal and vertical tail.
const BOXES: [([f64; 3], [f64; 3]); 4] = [
    ([0.0, 0.0, 0.0], [6.0, 0.8, 0.8]),
    ([0.5, 0.0, 0.0], [0.75, 7.45, 0.12]),
    ([-5.4, 0.0, 0.3], [0.5, 2.3, 0.08]),
    ([-5.4, 0.0, 1.5], [0.6, 0.08, 1.0]),
];

/// The clean frame, row-major, one byte per pixel.
pub fn render(world: &World, view: &View) -> Vec<u8> {
    let mut frame = background(world, view);
    if let Some(intruder) = &view.intruder {
        draw_intruder(world, view, intruder, &mut frame);
    }
    frame
        .iter()
        .map(|&v| {
            #[expect(
                clippy::cast_possible_truncation,
                clippy::cast_sign_loss,
                reason = "clamped to [0, 255]"
            )]
            let b = (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
            b
        })
        .collect()
}

/// Pixels shaded a chunk at a time, in passes: the ray–ground intersections of a chunk
/// (short, independent iterations the processor overlaps), then each pixel's terrain or
/// sky. The arithmetic per pixel is the same as in one pass, so are the bytes.
const CHUNK: usize = 256;

fn background(world: &World, view: &View) -> Vec<f64> {
    let p = &world.params;
    let height = (p.origin_height + view.own.z).max(1.0);
    let pixel_angle = 2.0 * HALF_HFOV_DEG.to_radians().tan() / p.width as f64;
    let psi = view.heading_deg.to_radians();
    // Horizontal unit vectors (east, north) of the camera's forward and right.
    let (fe, fnorth) = (psi.sin(), psi.cos());
    let (re, rnorth) = (psi.cos(), -psi.sin());
    let reach = height * (2.0 * EARTH_RADIUS + height);
    let mut out = vec![0.0; world.rays.len()];
    let mut ground = [Ground::default(); CHUNK];
    let chunks = world.rays.chunks(CHUNK).zip(world.sky.chunks(CHUNK));
    for ((rays, skies), out) in chunks.zip(out.chunks_mut(CHUNK)) {
        for (g, r) in ground.iter_mut().zip(rays) {
            // The ray against a sphere whose top is `height` below the camera.
            let b = (height + EARTH_RADIUS) * r.up;
            let disc = b * b - reach;
            let t = if disc >= 0.0 && b < 0.0 {
                -b - disc.sqrt()
            } else {
                -1.0
            };
            let de = r.forward * fe + r.right * re;
            let dn = r.forward * fnorth + r.right * rnorth;
            *g = Ground {
                t,
                footprint: t * pixel_angle / r.sqrt_down,
                east: view.own.x + t * de,
                north: view.own.y + t * dn,
                fade: -t / p.haze_range,
            };
        }
        for (((v, g), r), sky) in out.iter_mut().zip(&ground).zip(rays).zip(skies) {
            *v = if g.t > 0.0 {
                let terrain = world.terrain(g.east, g.north, g.footprint);
                p.haze + (terrain - p.haze) * g.fade.exp()
            } else {
                sky_behind(world, sky, view.heading_deg + r.azimuth_deg)
            };
        }
    }
    out
}

/// The sky behind a ray looking at `azimuth`: clear, or clouds over it.
fn sky_behind(world: &World, sky: &SkyRay, azimuth: f64) -> f64 {
    let p = &world.params;
    match sky.cloud_row.map(|row| world.cloud_in_row(row, azimuth)) {
        Some((density, detail)) if density > 0.0 => {
            let cloud = p.cloud_brightness + p.cloud_detail * detail;
            sky.clear + (cloud - sky.clear) * density
        }
        _ => sky.clear,
    }
}

/// Where a pixel's ray meets the ground (t > 0) and what shading it needs there.
#[derive(Clone, Copy, Default)]
struct Ground {
    t: f64,
    footprint: f64,
    east: f64,
    north: f64,
    /// The haze's exponent, −t / haze range.
    fade: f64,
}

/// The sky behind one pixel's ray, for every view (the camera is level).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkyRay {
    /// The clear sky's brightness, from the horizon's to the zenith's by elevation.
    pub clear: f64,
    /// Where the cloud texture's row for the ray's elevation starts, if the clouds reach it.
    pub cloud_row: Option<usize>,
}

/// The [`SkyRay`] of each of `rays`.
pub fn sky_rays(p: &WorldParams, rays: &[PixelRay]) -> Vec<SkyRay> {
    rays.iter()
        .map(|r| {
            let s = (r.elevation_deg / 25.0).clamp(0.0, 1.0);
            SkyRay {
                clear: p.sky_horizon + (p.sky_zenith - p.sky_horizon) * s,
                cloud_row: cloud_row(r.elevation_deg),
            }
        })
        .collect()
}

/// The intruder's camera-facing faces splatted into per-pixel coverage (projected area, px²)
/// and shade × coverage, plus the total projected area of the faces.
struct Splat {
    coverage: Vec<f64>,
    colour: Vec<f64>,
    touched: Vec<usize>,
    area: f64,
}

/// Splats every face of the four boxes that faces the camera (their projections tile the
/// silhouette), each sampled at ≤ 0.3 px spacing, each sample carrying its share of the
/// face's projected area: coverage is area-conserving.
fn splat_faces(world: &World, view: &View, intruder: &Intruder) -> Option<Splat> {
    let p = &world.params;
    let (w, h) = (p.width, p.height);
    let centre = camera::project(view.own, view.heading_deg, intruder.position);
    if centre.forward <= 1.0 {
        return None;
    }
    let scale = w as f64 / camera::WIDTH;
    let f_px = (w as f64 / 2.0) / HALF_HFOV_DEG.to_radians().tan();
    // Body frame (forward, left, up) → ENU, for a heading clockwise from north.
    let heading = intruder.heading_deg.to_radians();
    let fwd = Vector3::new(heading.sin(), heading.cos(), 0.0);
    let left = Vector3::new(-heading.cos(), heading.sin(), 0.0);
    let axes = [fwd, left, Vector3::z()];
    let mut out = Splat {
        coverage: vec![0.0; w * h],
        colour: vec![0.0; w * h],
        touched: Vec::new(),
        area: 0.0,
    };
    for (c, half) in BOXES {
        let box_centre = intruder.position + axes[0] * c[0] + axes[1] * c[1] + axes[2] * c[2];
        for axis in 0..3 {
            let facing = axes[axis].dot(&(view.own - box_centre)) >= 0.0;
            let normal = if facing { axes[axis] } else { -axes[axis] };
            let face_centre = box_centre + normal * half[axis];
            let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
            let (e1, e2) = (axes[a1] * half[a1], axes[a2] * half[a2]);
            let to_face = face_centre - view.own;
            let dist = to_face.norm();
            let cos = (normal.dot(&(-to_face)) / dist).abs();
            let area_px = 4.0 * half[a1] * half[a2] * cos * (f_px / dist).powi(2);
            if area_px <= 0.0 {
                continue;
            }
            out.area += area_px;
            let shade = match (axis, facing) {
                (2, true) => intruder.shades[0],
                (2, false) => intruder.shades[1],
                _ => intruder.shades[2],
            };
            let samples = |e: Vector3<f64>| {
                #[expect(
                    clippy::cast_possible_truncation,
                    clippy::cast_sign_loss,
                    reason = "small counts"
                )]
                let n = ((2.0 * e.norm() * f_px / dist / 0.3).ceil() as usize).clamp(1, 400);
                n
            };
            let (n1, n2) = (samples(e1), samples(e2));
            let weight = area_px / (n1 * n2) as f64;
            for s1 in 0..n1 {
                let u = (s1 as f64 + 0.5) / n1 as f64 * 2.0 - 1.0;
                for s2 in 0..n2 {
                    let v = (s2 as f64 + 0.5) / n2 as f64 * 2.0 - 1.0;
                    let pr =
                        camera::project(view.own, view.heading_deg, face_centre + e1 * u + e2 * v);
                    if pr.forward > 1.0 {
                        splat(
                            pr.xc * scale - 0.5,
                            pr.yc * scale - 0.5,
                            weight,
                            shade,
                            w,
                            h,
                            &mut out,
                        );
                    }
                }
            }
        }
    }
    Some(out)
}

/// Blends the intruder over `frame`: alpha = min(coverage, 1).
fn draw_intruder(world: &World, view: &View, intruder: &Intruder, frame: &mut [f64]) {
    let Some(s) = splat_faces(world, view, intruder) else {
        return;
    };
    for &i in &s.touched {
        let alpha = s.coverage[i].min(1.0);
        let c = s.colour[i] / s.coverage[i];
        frame[i] = frame[i] * (1.0 - alpha) + c * alpha;
    }
}

/// Adds `weight` bilinearly around pixel coordinates (x, y) (pixel centres at integers).
fn splat(x: f64, y: f64, weight: f64, shade: f64, w: usize, h: usize, out: &mut Splat) {
    let (x0, y0) = (floor(x), floor(y));
    let (fx, fy) = (x - x0, y - y0);
    for (dx, dy, k) in [
        (0.0, 0.0, (1.0 - fx) * (1.0 - fy)),
        (1.0, 0.0, fx * (1.0 - fy)),
        (0.0, 1.0, (1.0 - fx) * fy),
        (1.0, 1.0, fx * fy),
    ] {
        let (px, py) = (x0 + dx, y0 + dy);
        if px < 0.0 || py < 0.0 || px >= w as f64 || py >= h as f64 || k == 0.0 {
            continue;
        }
        #[expect(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "checked in range"
        )]
        let i = py as usize * w + px as usize;
        if out.coverage[i] == 0.0 {
            out.touched.push(i);
        }
        out.coverage[i] += weight * k;
        out.colour[i] += weight * k * shade;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::systems::daa::world::WorldParams;

    fn world() -> World {
        World::new(&WorldParams::default(), 7)
    }

    fn view(intruder: Option<Vector3<f64>>) -> View {
        View {
            own: Vector3::new(100.0, -200.0, 50.0),
            heading_deg: 30.0,
            intruder: intruder.map(|position| Intruder {
                position,
                heading_deg: 200.0,
                shades: [0.78, 0.22, 0.40],
            }),
        }
    }

    /// A point `range` m ahead of the ownship of [`view`] and `up` m above it.
    fn ahead(range: f64, up: f64) -> Vector3<f64> {
        let v = view(None);
        let h = v.heading_deg.to_radians();
        v.own + Vector3::new(h.sin() * range, h.cos() * range, up)
    }

    #[test]
    fn rendering_is_deterministic() {
        let w = world();
        let v = view(Some(ahead(800.0, 20.0)));
        let a = render(&w, &v);
        assert_eq!(
            a,
            render(&world(), &v),
            "same world, same geometry, same bytes"
        );
        assert_eq!(a.len(), 320 * 176);
    }

    #[test]
    fn a_target_outside_the_view_changes_nothing_and_one_inside_does() {
        let w = world();
        let empty = render(&w, &view(None));
        let behind = render(&w, &view(Some(ahead(-500.0, 0.0))));
        assert_eq!(empty, behind, "a target behind the camera");
        let p = WorldParams::default();
        let target = ahead(600.0, 30.0);
        let with = render(&w, &view(Some(target)));
        let pr = camera::project(view(None).own, 30.0, target);
        let (cx, cy) = (
            pr.xc * p.width as f64 / 1920.0,
            pr.yc * p.height as f64 / 1056.0,
        );
        let changed: Vec<usize> = (0..with.len()).filter(|&i| with[i] != empty[i]).collect();
        assert!(!changed.is_empty());
        for i in changed {
            let (x, y) = ((i % p.width) as f64, (i / p.width) as f64);
            assert!(
                (x - cx).abs() < 6.0 && (y - cy).abs() < 6.0,
                "changed pixel ({x}, {y}) far from ({cx}, {cy})"
            );
        }
    }

    #[test]
    fn splatting_conserves_area() {
        // Far (a sub-pixel blob) and near (several pixels): the coverage splatted equals the
        // faces' projected area, and a far target darkens the sky by about area × contrast.
        let w = world();
        for (range, up) in [(3000.0, 300.0), (600.0, 40.0)] {
            let v = view(Some(ahead(range, up)));
            let s = splat_faces(&w, &v, &v.intruder.unwrap()).unwrap();
            let total: f64 = s.coverage.iter().sum();
            assert!(
                (total - s.area).abs() < 1e-9 * s.area.max(1.0),
                "{total} vs {}",
                s.area
            );
            // Span 14.9 m → 17000/ρ full-resolution px → ×320/1920 here.
            let expected_span = 17_000.0 / (range * range + up * up).sqrt() / 6.0;
            assert!(s.area > 0.02 * expected_span * expected_span, "{}", s.area);
        }
        let empty = render(&w, &view(None));
        let v = view(Some(ahead(3000.0, 300.0)));
        let s = splat_faces(&w, &v, &v.intruder.unwrap()).unwrap();
        let with = render(&w, &v);
        let darkening: f64 = with
            .iter()
            .zip(&empty)
            .map(|(&a, &b)| (f64::from(b) - f64::from(a)) / 255.0)
            .sum();
        let contrast = 0.75 - 0.22;
        assert!(
            (darkening - s.area * contrast).abs() < 0.5 * s.area * contrast + 4.0 / 255.0,
            "darkening {darkening} against area {} × contrast",
            s.area
        );
    }

    #[test]
    fn the_horizon_lies_just_below_the_image_centre() {
        let w = world();
        // Horizon dip at 1579 m: ≈ 1.28°, i.e. ≈ 2.5 rows of 176 below the centre.
        let p = &w.params;
        let first_ground = (0..p.height)
            .find(|&j| {
                let r = w.rays[j * p.width + p.width / 2];
                let height = p.origin_height;
                let b = (height + EARTH_RADIUS) * r.up;
                b * b - height * (2.0 * EARTH_RADIUS + height) >= 0.0 && b < 0.0
            })
            .unwrap();
        let centre = p.height / 2;
        assert!(
            (centre + 1..=centre + 4).contains(&first_ground),
            "row {first_ground}"
        );
    }
}

#[cfg(test)]
mod golden {
    use super::*;
    use crate::systems::daa::world::WorldParams;

    /// A digest of frames over ranges from 60 m to 2 km, headings all round and intruders
    /// above and below: any change to the renderer's output bytes changes it (and with it
    /// every calibrated number of `pipelines/daa.yaml`).
    #[test]
    fn frames_render_to_the_recorded_bytes() {
        let world = World::new(&WorldParams::default(), 1);
        let mut all = blake3::Hasher::new();
        for k in 0..40u32 {
            let k = f64::from(k);
            let h = k * 9.1;
            let own = Vector3::new(k * 37.0, -k * 11.0, (k % 9.0) * 50.0 - 200.0);
            let range = 60.0 + k * 50.0;
            let view = View {
                own,
                heading_deg: h,
                intruder: Some(Intruder {
                    position: own
                        + Vector3::new(
                            h.to_radians().sin() * range,
                            h.to_radians().cos() * range,
                            (k % 7.0) * 20.0 - 60.0,
                        ),
                    heading_deg: k * 13.0,
                    shades: [0.78, 0.22, 0.40],
                }),
            };
            all.update(&render(&world, &view));
        }
        assert_eq!(
            all.finalize().to_hex().as_str(),
            "d5ec56db435c33bd0106e16abf556f7b67818e243daafb8a011d5b5076737f25"
        );
    }
}
