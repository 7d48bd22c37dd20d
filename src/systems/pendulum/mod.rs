//! The inverted pendulum (spec §2): dynamics, rule-based controller, perception error
//! model and the abstracted MDP its risk function is solved on.

pub mod controller;
pub mod dataset;
pub mod dynamics;
pub mod episode;
pub mod epoch_loss;
pub mod error_model;
pub mod render;
pub mod risk_function;
pub mod risk_mdp;
