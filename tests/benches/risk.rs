//! The risk solves, each alone: the pendulum's default solve (11 × 21 errors, 39 × 39 × 21
//! states), the same MDP written as files and solved through them (loading and checking
//! included, as `risk.mdp_solve` does), the DAA controller (hmax 300) and the DAA risk
//! solve. Prints wall and CPU seconds (median of a few runs) and the process's peak memory.
//!
//! Run: `cargo bench --bench risk`.

#[path = "clock.rs"]
mod clock;
use clock::bench;

use pipe::risk::atoms::CostAtoms;
use pipe::risk::dp::{Keep, solve};
use pipe::risk::mdp_files::{FileMdp, Outside, SystemNames, write_mdp};
use pipe::systems::daa::controller::Policy;
use pipe::systems::daa::risk_mdp::DaaRiskMdp;
use pipe::systems::pendulum::error_model::{ErrorGrid, ErrorModel};
use pipe::systems::pendulum::risk_mdp::PendulumRiskMdp;

fn main() {
    #[expect(clippy::print_stdout, reason = "a benchmark reports on stdout")]
    {
        println!("threads: {}", rayon::current_num_threads());
    }
    bench("pendulum solve (default, 11×21)", 3, || {
        let mdp = PendulumRiskMdp::new(ErrorModel::paper(ErrorGrid::Default));
        solve(&mdp, &CostAtoms::pendulum(), Keep::Top)
    });
    let dir = tempfile::tempdir().expect("a temporary folder");
    let mdp = PendulumRiskMdp::new(ErrorModel::paper(ErrorGrid::Default));
    let names = |n: &[&str]| n.iter().map(|s| (s.to_string(), String::new())).collect();
    let system = SystemNames {
        state: names(&["theta", "omega"]),
        error: names(&["eps_theta", "eps_omega"]),
        cost: "|θ| at the horizon".into(),
    };
    let rows = write_mdp(
        dir.path(),
        &mdp,
        &mdp.errors.grid,
        &CostAtoms::pendulum(),
        &system,
        Outside::Clamp,
    )
    .expect("the pendulum's MDP written");
    #[expect(clippy::print_stdout, reason = "a benchmark reports on stdout")]
    {
        println!("pendulum MDP as files: {rows} transitions");
    }
    bench(
        "pendulum solve through files (load + check + solve)",
        3,
        || {
            let m = FileMdp::load(dir.path()).expect("the written MDP loads");
            solve(&m, m.atoms(), Keep::Top)
        },
    );
    bench("DAA controller solve (hmax 300)", 5, || {
        Policy::solve(300.0)
    });
    let policy = Policy::solve(300.0);
    bench("DAA risk solve (hmax 300)", 5, || {
        solve(&DaaRiskMdp::new(&policy), &CostAtoms::daa(), Keep::All)
    });
}
