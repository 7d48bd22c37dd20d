//! Vision-based detect-and-avoid (spec §3–§5): the MDP, the controller solved by dynamic
//! programming, the detection error model, the risk MDP, the marginal risk weights, the
//! camera and its box labels, the synthetic world, its renderer and the camera's sensor,
//! the encounter model, the closed loop and how perception fared in it.

pub mod camera;
pub mod closed_loop;
pub mod controller;
pub mod detection;
pub mod detection_stats;
pub mod detections;
pub mod encounter;
pub mod geometry;
pub mod marginal;
pub mod mdp;
pub mod render;
pub mod risk_labels;
pub mod risk_mdp;
pub mod risk_sampler;
pub mod sensor;
pub mod step_risk;
pub mod texture;
pub mod world;
