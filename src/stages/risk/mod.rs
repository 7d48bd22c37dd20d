//! Kinds of risk-driven design for a system of the user's own: an MDP written as files
//! ([`crate::risk::mdp_files`]) solved by the same DP, and its risk written in formats a
//! Python script reads without `pipe` (`.npy` with a JSON sidecar, and Parquet).

pub mod accept;
pub mod export;
pub mod mdp_solve;
pub mod solved;
