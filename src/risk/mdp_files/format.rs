//! `mdp.json`: the grids, the layer count, the cost atoms and what the dimensions mean.

use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::value::RawValue;

use crate::risk::atoms::CostAtoms;
use crate::risk::grid::{MAX_DIMS, RectangleGrid, linspace};

/// The format version this build reads and writes.
pub const FORMAT: u32 = 1;

/// What `mdp.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MdpSpec {
    /// The format version (1).
    pub format: u32,
    /// The state grid of one layer, one entry per dimension (the first varies fastest in a
    /// vertex index).
    pub state: Vec<Axis>,
    /// The error grid, likewise.
    pub error: Vec<Axis>,
    /// Layers: time-to-go 0..layers (layer 0 has only terminal rows).
    pub layers: usize,
    /// The cost atoms: a list, or `{min, max, count}` evenly spaced.
    pub atoms: AtomsSpec,
    /// What the cost means (it goes into reports).
    #[serde(default)]
    pub cost: String,
    /// What a successor outside the state grid means: `reject` (the default: an error naming
    /// the row) or `clamp` (interpolated at the grid's edge, as the built-in pendulum does).
    #[serde(default)]
    pub outside: Outside,
}

/// One dimension of a grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// Its name, e.g. `p`.
    pub name: String,
    /// Its unit, e.g. `m`.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub unit: String,
    /// Strictly increasing cut points.
    #[serde(deserialize_with = "exact_list")]
    pub cuts: Vec<f64>,
}

/// The cost atoms.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum AtomsSpec {
    /// Strictly increasing values.
    Values(Vec<f64>),
    /// `count` values evenly spaced from `min` to `max`.
    Range {
        /// The first atom.
        min: f64,
        /// The last.
        max: f64,
        /// How many (≥ 2).
        count: usize,
    },
}

/// A number read from its JSON text correctly rounded (`str::parse`): serde_json's default
/// float parser may land one ulp away, which would move every interpolation weight of a grid
/// a script wrote with the very doubles it meant.
fn exact<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let raw = <&RawValue>::deserialize(d)?;
    raw.get()
        .trim()
        .parse::<f64>()
        .map_err(|_| D::Error::custom(format!("`{}` is not a number", raw.get())))
}

/// A list of numbers, each read as [`exact`] does.
fn exact_list<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let raws = <Vec<&RawValue>>::deserialize(d)?;
    raws.iter()
        .map(|r| {
            r.get()
                .trim()
                .parse::<f64>()
                .map_err(|_| D::Error::custom(format!("`{}` is not a number", r.get())))
        })
        .collect()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AtomsRange {
    #[serde(deserialize_with = "exact")]
    min: f64,
    #[serde(deserialize_with = "exact")]
    max: f64,
    count: usize,
}

impl<'de> Deserialize<'de> for AtomsSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<AtomsSpec, D::Error> {
        let raw = <&RawValue>::deserialize(d)?;
        if raw.get().trim_start().starts_with('[') {
            let mut de = serde_json::Deserializer::from_str(raw.get());
            exact_list(&mut de)
                .map(AtomsSpec::Values)
                .map_err(D::Error::custom)
        } else {
            let r: AtomsRange = serde_json::from_str(raw.get()).map_err(|e| {
                D::Error::custom(format!(
                    "`atoms` is a list of numbers or {{min, max, count}}: {e}"
                ))
            })?;
            Ok(AtomsSpec::Range {
                min: r.min,
                max: r.max,
                count: r.count,
            })
        }
    }
}

/// What a successor outside the state grid means.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Outside {
    /// A successor outside the grid is an error.
    #[default]
    Reject,
    /// It is interpolated at the grid's edge.
    Clamp,
}

impl MdpSpec {
    /// The state grid of one layer.
    pub fn state_grid(&self) -> Result<RectangleGrid, String> {
        grid("state", &self.state)
    }

    /// The error grid.
    pub fn error_grid(&self) -> Result<RectangleGrid, String> {
        grid("error", &self.error)
    }

    /// The atoms.
    pub fn cost_atoms(&self) -> Result<CostAtoms, String> {
        let values = match &self.atoms {
            AtomsSpec::Values(v) => v.clone(),
            AtomsSpec::Range { min, max, count } => {
                if *count < 2 || min.partial_cmp(max) != Some(std::cmp::Ordering::Less) {
                    return Err(format!(
                        "`atoms` {{min: {min}, max: {max}, count: {count}}} needs min < max and count ≥ 2"
                    ));
                }
                linspace(*min, *max, *count)
            }
        };
        CostAtoms::new(values).map_err(|e| format!("`atoms`: {e}"))
    }

    /// The problems with the header itself (before any table is read).
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.format != FORMAT {
            out.push(format!(
                "`format` is {}; this build reads format {FORMAT}",
                self.format
            ));
        }
        if self.layers == 0 {
            out.push("`layers` is 0; it counts time-to-go 0..layers, so at least 1".into());
        }
        out.extend(self.state_grid().err());
        out.extend(self.error_grid().err());
        out.extend(self.cost_atoms().err());
        out
    }
}

fn grid(what: &str, axes: &[Axis]) -> Result<RectangleGrid, String> {
    if axes.is_empty() || axes.len() > MAX_DIMS {
        return Err(format!(
            "`{what}` has {} dimensions; 1 to {MAX_DIMS} are supported",
            axes.len()
        ));
    }
    for a in axes {
        if a.cuts.is_empty()
            || a.cuts.iter().any(|x| !x.is_finite())
            || a.cuts.windows(2).any(|w| w[0] >= w[1])
        {
            return Err(format!(
                "`{what}` dimension `{}`: cuts must be finite and strictly increasing",
                a.name
            ));
        }
    }
    RectangleGrid::new(axes.iter().map(|a| a.cuts.clone()).collect())
        .map_err(|e| format!("`{what}`: {e}"))
}
