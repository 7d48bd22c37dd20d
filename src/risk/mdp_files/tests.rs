use super::*;
use crate::risk::dp::{Keep, solve};
use crate::risk::grid::linspace;
use crate::systems::daa::controller::Policy;
use crate::systems::daa::risk_mdp::DaaRiskMdp;
use crate::systems::pendulum::error_model::{ErrorGrid, ErrorModel};
use crate::systems::pendulum::risk_mdp::PendulumRiskMdp;

fn named(names: &[&str]) -> Vec<(String, String)> {
    names
        .iter()
        .map(|n| (n.to_string(), String::new()))
        .collect()
}

/// Solves `mdp` directly and through files written by [`write_mdp`]; the tables must be
/// the same bits (same successors in the same order, the same sums in the same order).
fn same_through_files(
    mdp: &dyn RiskMdp,
    errors: &RectangleGrid,
    atoms: &CostAtoms,
    names: &SystemNames,
    outside: Outside,
    keep: Keep,
) {
    let dir = tempfile::tempdir().unwrap();
    let rows = write_mdp(dir.path(), mdp, errors, atoms, names, outside).unwrap();
    let loaded = FileMdp::load(dir.path()).unwrap();
    assert_eq!(loaded.transitions(), rows);
    assert_eq!(
        loaded.atoms().values(),
        atoms.values(),
        "atoms round-trip exactly"
    );
    let built_in = solve(mdp, atoms, keep);
    let through = solve(&loaded, loaded.atoms(), keep);
    assert_eq!(built_in.kept, through.kept);
    for (a, b) in built_in.q.iter().zip(&through.q) {
        assert_eq!(a.len(), b.len());
        let differ = a
            .iter()
            .zip(b)
            .filter(|(x, y)| x.to_bits() != y.to_bits())
            .count();
        assert_eq!(differ, 0, "{differ} of {} probabilities differ", a.len());
    }
}

#[test]
fn the_pendulum_solves_to_the_same_bits_through_files() {
    let mdp = PendulumRiskMdp::with_grid(ErrorModel::paper(ErrorGrid::Default), 6);
    let names = SystemNames {
        state: named(&["theta", "omega"]),
        error: named(&["eps_theta", "eps_omega"]),
        cost: "|θ| at the end of the horizon".into(),
    };
    let errors = mdp.errors.grid.clone();
    // Successors beyond ±π/4 are interpolated at the grid's edge, as the built-in MDP does.
    same_through_files(
        &mdp,
        &errors,
        &CostAtoms::pendulum(),
        &names,
        Outside::Clamp,
        Keep::Top,
    );
}

#[test]
fn the_daa_solves_to_the_same_bits_through_files() {
    let policy = Policy::solve(300.0);
    let mdp = DaaRiskMdp::new(&policy);
    let names = SystemNames {
        state: named(&["h", "dh", "a_prev"]),
        error: named(&["detected"]),
        cost: "150 − |h| at τ = 0".into(),
    };
    same_through_files(
        &mdp,
        &DaaRiskMdp::error_grid(),
        &CostAtoms::daa(),
        &names,
        Outside::Clamp,
        Keep::All,
    );
}

/// A two-state chain over two layers, written as a user's script would, then damaged.
struct Chain {
    dir: tempfile::TempDir,
}

impl Chain {
    /// State x ∈ {0, 1}, error ε ∈ {0, 1} (p 0.7 / 0.3); from layer 1 a state moves to
    /// x' = ε with probability 1; layer 0 ends with cost x.
    fn new() -> Chain {
        let dir = tempfile::tempdir().unwrap();
        let spec = serde_json::json!({
            "format": 1,
            "state": [{"name": "x", "unit": "m", "cuts": [0.0, 1.0]}],
            "error": [{"name": "eps", "cuts": [0.0, 1.0]}],
            "layers": 2,
            "atoms": {"min": 0.0, "max": 1.0, "count": 3},
            "cost": "x at the end",
        });
        std::fs::write(dir.path().join(SPEC_FILE), spec.to_string()).unwrap();
        std::fs::create_dir_all(dir.path().join(TRANSITIONS_DIR)).unwrap();
        let c = Chain { dir };
        c.floats(ERROR_MODEL_FILE, &[2, 2], &[0.7, 0.3, 0.7, 0.3]);
        let mut rows = Vec::new();
        for layer in 0..2u64 {
            for state in 0..2u64 {
                for error in 0..2u64 {
                    rows.push((layer, state, error));
                }
            }
        }
        c.ints(
            "layer",
            &rows.iter().map(|r| r.0 as i64).collect::<Vec<_>>(),
        );
        c.ints(
            "state",
            &rows.iter().map(|r| r.1 as i64).collect::<Vec<_>>(),
        );
        c.ints(
            "error",
            &rows.iter().map(|r| r.2 as i64).collect::<Vec<_>>(),
        );
        c.column("prob", &[1.0; 8]);
        let terminal: Vec<i64> = rows.iter().map(|r| i64::from(r.0 == 0)).collect();
        c.ints("terminal", &terminal);
        let cost: Vec<f64> = rows
            .iter()
            .map(|r| if r.0 == 0 { r.1 as f64 } else { f64::NAN })
            .collect();
        c.column("cost", &cost);
        let x0: Vec<f64> = rows
            .iter()
            .map(|r| if r.0 == 0 { f64::NAN } else { r.2 as f64 })
            .collect();
        c.column("x0", &x0);
        c
    }

    fn floats(&self, name: &str, shape: &[u64], v: &[f64]) {
        write::write_npy(&self.dir.path().join(name), shape, v).unwrap();
    }

    fn column(&self, name: &str, v: &[f64]) {
        let path = self
            .dir
            .path()
            .join(TRANSITIONS_DIR)
            .join(format!("{name}.npy"));
        write::write_npy(&path, &[v.len() as u64], v).unwrap();
    }

    fn ints(&self, name: &str, v: &[i64]) {
        let path = self
            .dir
            .path()
            .join(TRANSITIONS_DIR)
            .join(format!("{name}.npy"));
        write::write_npy(&path, &[v.len() as u64], v).unwrap();
    }

    fn error(&self) -> String {
        match FileMdp::load(self.dir.path()) {
            Ok(_) => panic!("loaded a damaged MDP"),
            Err(e) => format!("{e:#}"),
        }
    }
}

#[test]
fn a_chain_solves_to_its_hand_computed_distribution() {
    let c = Chain::new();
    let mdp = FileMdp::load(c.dir.path()).unwrap();
    let sol = solve(&mdp, mdp.atoms(), Keep::All);
    // Top layer: any state ends at x' = ε, so cost 0 w.p. 0.7 (ε = 0) and 1 w.p. 0.3, and
    // given ε = 1 the cost is 1 surely.
    assert_eq!(sol.dist(1, 0, 1), &[0.0, 0.0, 1.0]);
    assert_eq!(sol.dist(1, 1, 0), &[1.0, 0.0, 0.0]);
    assert_eq!(sol.dist(0, 1, 0), &[0.0, 0.0, 1.0]);
    assert_eq!(linspace(0.0, 1.0, 3), mdp.atoms().values());
}

#[test]
fn a_probability_row_that_does_not_sum_to_one_is_named() {
    let c = Chain::new();
    c.column("prob", &[1.0, 1.0, 1.0, 1.0, 1.0, 0.9, 1.0, 1.0]);
    let e = c.error();
    assert!(
        e.contains("layer 1, state 0 (x = 0), error 1 (eps = 1)"),
        "{e}"
    );
    assert!(e.contains("sum to 0.9"), "{e}");
}

#[test]
fn a_probability_outside_zero_one_names_its_row() {
    let c = Chain::new();
    c.column("prob", &[1.0, 1.0, 1.0, -0.5, 1.0, 1.0, 1.0, 1.0]);
    let e = c.error();
    assert!(
        e.contains("transitions row 3") && e.contains("outside [0, 1]"),
        "{e}"
    );
}

#[test]
fn a_successor_outside_the_grid_names_its_row_and_the_way_out() {
    let c = Chain::new();
    c.column(
        "x0",
        &[f64::NAN, f64::NAN, f64::NAN, f64::NAN, 0.0, 1.5, 0.0, 1.0],
    );
    let e = c.error();
    assert!(e.contains("transitions row 5"), "{e}");
    assert!(
        e.contains("x = 1.5 lies outside the state grid [0, 1]"),
        "{e}"
    );
    assert!(e.contains("outside: clamp"), "{e}");
}

#[test]
fn a_nan_cost_names_its_row() {
    let c = Chain::new();
    c.column(
        "cost",
        &[
            0.0,
            0.0,
            f64::NAN,
            1.0,
            f64::NAN,
            f64::NAN,
            f64::NAN,
            f64::NAN,
        ],
    );
    let e = c.error();
    assert!(
        e.contains("transitions row 2") && e.contains("not finite"),
        "{e}"
    );
    assert!(e.contains("layer 0, state 1 (x = 1), error 0"), "{e}");
}

#[test]
fn a_missing_vertex_is_named() {
    let c = Chain::new();
    // Drop row 6 (layer 1, state 1, error 0) from every column.
    let drop = |v: Vec<f64>| -> Vec<f64> {
        v.into_iter()
            .enumerate()
            .filter(|(i, _)| *i != 6)
            .map(|(_, x)| x)
            .collect()
    };
    c.ints("layer", &[0, 0, 0, 0, 1, 1, 1]);
    c.ints("state", &[0, 0, 1, 1, 0, 0, 1]);
    c.ints("error", &[0, 1, 0, 1, 0, 1, 1]);
    c.ints("terminal", &[1, 1, 1, 1, 0, 0, 0]);
    c.column("prob", &[1.0; 7]);
    c.column(
        "cost",
        &drop(vec![
            0.0,
            0.0,
            1.0,
            1.0,
            f64::NAN,
            f64::NAN,
            f64::NAN,
            f64::NAN,
        ]),
    );
    c.column(
        "x0",
        &drop(vec![
            f64::NAN,
            f64::NAN,
            f64::NAN,
            f64::NAN,
            0.0,
            1.0,
            0.0,
            1.0,
        ]),
    );
    let e = c.error();
    assert!(
        e.contains("no transitions for layer 1, state 1 (x = 1), error 0 (eps = 0)"),
        "{e}"
    );
}

#[test]
fn a_layer_count_that_disagrees_with_the_table_is_named() {
    let c = Chain::new();
    let spec = std::fs::read_to_string(c.dir.path().join(SPEC_FILE)).unwrap();
    std::fs::write(
        c.dir.path().join(SPEC_FILE),
        spec.replace("\"layers\":2", "\"layers\":3"),
    )
    .unwrap();
    c.floats(ERROR_MODEL_FILE, &[2, 2], &[0.7, 0.3, 0.7, 0.3]);
    let e = c.error();
    assert!(
        e.contains("layers 0..1") && e.contains("`layers: 3`"),
        "{e}"
    );
}

#[test]
fn columns_of_different_lengths_and_a_bad_error_model_are_named() {
    let c = Chain::new();
    c.column("prob", &[1.0; 7]);
    let e = c.error();
    assert!(
        e.contains("transitions/prob.npy has 7 rows, but transitions/layer.npy has 8"),
        "{e}"
    );
    let c = Chain::new();
    c.floats(ERROR_MODEL_FILE, &[2, 2], &[0.7, 0.2, 0.7, 0.3]);
    let e = c.error();
    assert!(
        e.contains("error_model.npy at state 0 (x = 0)") && e.contains("sum to 0.8999"),
        "{e}"
    );
    let c = Chain::new();
    c.floats(ERROR_MODEL_FILE, &[4], &[0.7, 0.3, 0.7, 0.3]);
    assert!(c.error().contains("error_model.npy has shape [4]"));
}

#[test]
fn a_bad_header_is_named() {
    let c = Chain::new();
    std::fs::write(
        c.dir.path().join(SPEC_FILE),
        r#"{"format": 1, "state": []}"#,
    )
    .unwrap();
    let e = c.error();
    assert!(e.starts_with("mdp.json: "), "{e}");
    let spec = serde_json::json!({
        "format": 1,
        "state": [{"name": "x", "cuts": [1.0, 0.0]}],
        "error": [{"name": "eps", "cuts": [0.0, 1.0]}],
        "layers": 2,
        "atoms": [0.0, 1.0],
    });
    std::fs::write(c.dir.path().join(SPEC_FILE), spec.to_string()).unwrap();
    let e = c.error();
    assert!(
        e.contains("dimension `x`: cuts must be finite and strictly increasing"),
        "{e}"
    );
}
