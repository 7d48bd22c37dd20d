//! Vision-based detect-and-avoid (spec §3): the MDP, the controller solved by dynamic
//! programming, the detection error model, the risk MDP, and the marginal risk weights.

pub mod controller;
pub mod detection;
pub mod geometry;
pub mod marginal;
pub mod mdp;
pub mod risk_mdp;
pub mod risk_sampler;
