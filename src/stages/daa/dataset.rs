//! Stage kind `daa.dataset`: a detector data set as geometries and labels, not pixels
//! (10 000 images would be 563 MB; consumers render them in memory from the world). Samplers:
//! `fov` (§4.2, the baseline and validation sets), `state` (§4.3, the error-model set) and
//! `risk` (§3.9: FOV-uniform proposals accepted by the marginal risk weight w(h, τ)/15 + 0.01
//! of the design tables bound as `controller`, `tables`, `weights`; CVaR level `alpha`; the
//! other samplers leave those inputs unused, so one stage can sweep `sampler: [fov, risk]`).
//! Each image also gets its intruder shades (the world's defaults ± jitter), so rendering it
//! again gives the same bytes. Writes `dataset.json`, `labels.{csv,parquet}` (§4.5 box at full
//! resolution, whether the centre is in view) and `mosaic.png`: the first images with their
//! true boxes drawn, so a person can see what the detector sees.

use nalgebra::Vector3;
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Run, Stage, StageContext};
use crate::report::image::{GrayPanel, outline_box, write_gray};
use crate::report::table::write_table;
use crate::risk::weight::WeightRule;
use crate::stages::daa::artifacts::DataInfo;
use crate::stages::daa::design_risk::{self, DesignRisk, design_hmax, is_design_hmax};
use crate::stages::daa::world::WorldStage;
use crate::stages::json_file::JsonArtifact as _;
use crate::stages::params;
use crate::systems::daa::camera::{self, Projection};
use crate::systems::daa::geometry::{
    FOV_MAX_DEPTH, FOV_MIN_DEPTH, Geometry, sample_fov_to, sample_state_uniform,
};
use crate::systems::daa::render::{Intruder, View, render};
use crate::systems::daa::risk_sampler::{Weigher, WeightMap, sample_risk_states};
use crate::systems::daa::world::World;

/// Which geometries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Sampler {
    /// The intruder inside the field of view (§4.2).
    Fov,
    /// On a collision course, in view or not (§4.3).
    State,
    /// FOV-uniform, accepted by risk weight (§3.9).
    Risk,
}

impl Sampler {
    /// Its name in a pipeline file.
    pub fn name(self) -> &'static str {
        match self {
            Sampler::Fov => "fov",
            Sampler::State => "state",
            Sampler::Risk => "risk",
        }
    }
}

/// Params of `daa.dataset`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Dataset {
    /// The sampler.
    pub sampler: Sampler,
    /// How many images.
    pub size: usize,
    /// The seed of the draws.
    pub seed: u64,
    /// Images shown in `mosaic.png`.
    #[serde(default = "eight")]
    pub mosaic: usize,
    /// CVaR level of the risk weight (`risk` only; 0 as the paper).
    #[serde(default, skip_serializing_if = "params::is_default")]
    pub alpha: f64,
    /// The hmax the bound tables must be solved for (`risk` only).
    #[serde(default = "design_hmax", skip_serializing_if = "is_design_hmax")]
    pub hmax: f64,
    /// The farthest the intruder is ahead, m (`fov` and `risk`; 2000 as the paper): a
    /// nearer cap is an easier world, for small budgets that must still detect.
    #[serde(default = "fov_max_depth", skip_serializing_if = "is_fov_max_depth")]
    pub max_depth: f64,
}

fn eight() -> usize {
    8
}

fn fov_max_depth() -> f64 {
    FOV_MAX_DEPTH
}

fn is_fov_max_depth(d: &f64) -> bool {
    *d == FOV_MAX_DEPTH
}

/// One image: where the aircraft are and how the intruder is shaded.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Image {
    pub geometry: Geometry,
    pub(crate) shades: [f64; 3],
}

impl Image {
    /// What the camera sees.
    pub fn view(&self) -> View {
        let g = &self.geometry;
        View {
            own: Vector3::new(g.e0, g.n0, g.u0),
            heading_deg: g.psi0,
            intruder: Some(Intruder {
                position: Vector3::new(g.e1, g.n1, g.u1),
                heading_deg: g.psi1,
                shades: self.shades,
            }),
        }
    }

    /// The §4.5 label at full resolution.
    pub fn label(&self) -> Projection {
        let g = &self.geometry;
        camera::project(
            Vector3::new(g.e0, g.n0, g.u0),
            g.psi0,
            Vector3::new(g.e1, g.n1, g.u1),
        )
    }
}

/// The artifact.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ImageSet {
    pub sampler: Sampler,
    pub(crate) seed: u64,
    pub images: Vec<Image>,
    /// Proposals the risk sampler drew to accept the images.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) proposals: Option<usize>,
}

impl crate::stages::json_file::JsonArtifact for ImageSet {
    const FILE: &'static str = "dataset.json";
}

impl ImageSet {
    /// How it was drawn.
    pub fn info(&self) -> DataInfo {
        DataInfo {
            sampler: self.sampler,
            size: self.images.len(),
            seed: self.seed,
        }
    }
}

/// Draws `size` images (geometry, then shades, per image).
fn draw(world: &World, d: &Dataset) -> Vec<Image> {
    let mut rng = ChaCha8Rng::seed_from_u64(d.seed);
    (0..d.size)
        .map(|_| {
            let geometry = match d.sampler {
                Sampler::Fov | Sampler::Risk => sample_fov_to(&mut rng, d.max_depth),
                Sampler::State => sample_state_uniform(&mut rng),
            };
            Image {
                geometry,
                shades: world.params.jittered_shades(&mut rng),
            }
        })
        .collect()
}

/// Draws `size` risk-weighted geometries, then each one's shades; returns the proposals too.
fn draw_risk(world: &World, weigher: &Weigher<'_>, d: &Dataset) -> (Vec<Image>, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(d.seed);
    // Stream 1: a risk set and a FOV set of one seed share no draws.
    rng.set_stream(1);
    let accepted = sample_risk_states(&mut rng, d.size, weigher, d.max_depth);
    let images = accepted
        .samples
        .iter()
        .map(|s| Image {
            geometry: s.geometry,
            shades: world.params.jittered_shades(&mut rng),
        })
        .collect();
    (images, accepted.proposals)
}

/// The image with its true box outlined in white (render resolution).
fn outlined(world: &World, image: &Image) -> Vec<f64> {
    let mut px: Vec<f64> = render(world, &image.view())
        .into_iter()
        .map(|b| f64::from(b) / 255.0)
        .collect();
    let l = image.label();
    if l.forward > 0.0 {
        let corners = box_corners(world, (l.xc, l.yc, l.width, l.height), 2.0);
        outline_box(&mut px, world.params.width, corners, 1.0);
    }
    px
}

/// The corners of a full-resolution box `(xc, yc, width, height)` in render pixels, grown by
/// `margin` pixels so the outline does not cover the target.
pub(crate) fn box_corners(world: &World, b: (f64, f64, f64, f64), margin: f64) -> [f64; 4] {
    let s = world.params.width as f64 / camera::WIDTH;
    let (xc, yc, w, h) = b;
    [
        (xc - w / 2.0) * s - margin,
        (yc - h / 2.0) * s - margin,
        (xc + w / 2.0) * s + margin,
        (yc + h / 2.0) * s + margin,
    ]
}

/// Input `world`.
pub const WORLD: InputDecl = InputDecl::one("world", "a `daa.world`").from(&["daa.world"]);

impl Stage for Dataset {
    const KIND: &'static str = "daa.dataset";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "draws detector images as geometries and labels (sampler fov | state | risk)";
    const INPUTS: &'static [InputDecl] = &[
        WORLD,
        design_risk::CONTROLLER.optional(),
        design_risk::TABLES.optional(),
        design_risk::WEIGHTS.optional(),
    ];

    fn validate(&self) -> Vec<ParamIssue> {
        let mut out = params::issues([
            params::at_least("size", self.size, 1),
            params::alpha("alpha", self.alpha),
            params::positive("hmax", self.hmax),
        ]);
        if !(self.max_depth > FOV_MIN_DEPTH && self.max_depth <= FOV_MAX_DEPTH) {
            out.push(ParamIssue::new(
                "max_depth",
                format!(
                    "is {}; the intruder is {FOV_MIN_DEPTH} to {FOV_MAX_DEPTH} m ahead, so it \
                     lies in ({FOV_MIN_DEPTH}, {FOV_MAX_DEPTH}]",
                    self.max_depth
                ),
            ));
        }
        if self.sampler == Sampler::State && self.max_depth != FOV_MAX_DEPTH {
            out.push(ParamIssue::new(
                "max_depth",
                "caps the FOV-uniform draws; sampler `state` draws collision courses (use \
                 sampler `fov` or `risk`)",
            ));
        }
        if self.sampler != Sampler::Risk && self.alpha != 0.0 {
            out.push(ParamIssue::new(
                "alpha",
                format!(
                    "weighs risk-driven proposals; sampler `{}` draws none (use sampler `risk`)",
                    self.sampler.name()
                ),
            ));
        }
        out
    }
}

impl Run for Dataset {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let world = WorldStage::build(ctx.input(WORLD.name)?)?;
        let (images, proposals) = if self.sampler == Sampler::Risk {
            let risk = DesignRisk::load(ctx, self.hmax)?;
            let marginal = risk.marginal();
            let weigher = if self.alpha == 0.0 {
                Weigher::Table(WeightMap::new(&marginal, WeightRule::MaxMinusMin))
            } else {
                Weigher::Exact {
                    marginal: &marginal,
                    alpha: self.alpha,
                    rule: WeightRule::MaxMinusMin,
                }
            };
            let (images, proposals) = draw_risk(&world, &weigher, self);
            ctx.log(&format!(
                "accepted {} of {proposals} proposals ({:.1} %)",
                images.len(),
                100.0 * images.len() as f64 / proposals as f64
            ))?;
            (images, Some(proposals))
        } else {
            // Bound risk inputs are unused here (a matrix over `sampler` binds them to all).
            (draw(&world, self), None)
        };
        let labels: Vec<Projection> = images.iter().map(Image::label).collect();
        let col = |f: fn(&Projection) -> f64| labels.iter().map(f).collect();
        write_table(
            ctx.out_dir(),
            "labels",
            vec![
                ("xc", col(|l| l.xc)),
                ("yc", col(|l| l.yc)),
                ("width", col(|l| l.width)),
                ("height", col(|l| l.height)),
                ("range", col(|l| l.range)),
                ("in_view", col(|l| f64::from(u8::from(l.in_view())))),
            ],
        )?;
        let shown: Vec<Vec<f64>> = images
            .iter()
            .take(self.mosaic)
            .map(|im| outlined(&world, im))
            .collect();
        let titles: Vec<String> = labels
            .iter()
            .take(self.mosaic)
            .map(|l| format!("{:.0} m", l.range))
            .collect();
        let panels: Vec<GrayPanel<'_>> = shown
            .iter()
            .zip(&titles)
            .map(|(v, t)| GrayPanel {
                title: t,
                rows: world.params.height,
                cols: world.params.width,
                values: v,
            })
            .collect();
        if !panels.is_empty() {
            write_gray(ctx.out_dir(), "mosaic", &panels, 1)?;
        }
        ImageSet {
            sampler: self.sampler,
            seed: self.seed,
            images,
            proposals,
        }
        .write(ctx.out_dir())
    }
}
