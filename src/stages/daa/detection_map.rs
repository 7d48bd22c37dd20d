//! Stage kind `daa.detection_map`: the nominal detection model p_detect(|h|, τ) over
//! (τ, h) (paper fig. `daa_em`), as a table and heatmap.

use serde::{Deserialize, Serialize};

use crate::engine::{ParamIssue, Run, Stage, StageContext};
use crate::report::heatmap::{Heatmap, write_heatmap};
use crate::report::table::write_table;
use crate::risk::grid::linspace;
use crate::stages::params;
use crate::systems::daa::detection::p_detect;

/// Params of `daa.detection_map`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DetectionMap {
    /// |h| range shown.
    pub hmax: f64,
    /// Points per axis.
    pub resolution: usize,
}

impl Stage for DetectionMap {
    const KIND: &'static str = "daa.detection_map";
    const VERSION: u32 = 1;
    const DOC: &'static str = "the detection probability model over (τ, h)";
    const PUBLISH: bool = true;

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::positive("hmax", self.hmax),
            params::at_least("resolution", self.resolution, 2),
        ])
    }
}

impl Run for DetectionMap {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let taus = linspace(0.0, 40.0, self.resolution);
        let hs = linspace(-self.hmax, self.hmax, self.resolution);
        let (mut ct, mut ch, mut p) = (vec![], vec![], vec![]);
        for &h in &hs {
            for &t in &taus {
                ct.push(t);
                ch.push(h);
                p.push(p_detect(h, t));
            }
        }
        write_table(
            ctx.out_dir(),
            "p_detect",
            vec![("tau", ct), ("h", ch), ("p_detect", p.clone())],
        )?;
        write_heatmap(
            ctx.out_dir(),
            "p_detect",
            &Heatmap {
                title: "p_detect(|h|, τ)",
                x_label: "τ (s)",
                y_label: "h (m)",
                xs: &taus,
                ys: &hs,
                values: &p,
                range: (0.0, 1.0),
            },
        )
    }
}
