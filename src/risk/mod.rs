//! Pure numerics of risk-driven design: rectangle grids and their multilinear interpolants,
//! power-spaced grids, cost atoms, distributional backward induction, CVaR, ρ(s, ε) from
//! solved tables, risk weights and rejection sampling. Knows nothing of the engine or of
//! libtorch. Every rule follows `shared/spec/risk-driven-design.md` §1.

pub mod atoms;
pub mod cvar;
pub mod dp;
pub mod grid;
pub mod mdp_files;
pub mod monte_carlo;
pub mod rejection;
pub mod solution_io;
pub mod tables;
pub mod weight;
