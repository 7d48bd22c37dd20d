//! The risk solves, each alone: the pendulum's default solve (11 × 21 errors, 39 × 39 × 21
//! states), the DAA controller (hmax 300) and the DAA risk solve. Prints wall and CPU
//! seconds (median of a few runs) and the process's peak memory.
//!
//! Run: `cargo bench --bench risk`.

use std::time::Instant;

#[path = "clock.rs"]
mod clock;
use clock::{cpu_seconds, peak_rss_mb};

use pipe::risk::atoms::CostAtoms;
use pipe::risk::dp::{Keep, solve};
use pipe::systems::daa::controller::Policy;
use pipe::systems::daa::risk_mdp::DaaRiskMdp;
use pipe::systems::pendulum::error_model::{ErrorGrid, ErrorModel};
use pipe::systems::pendulum::risk_mdp::PendulumRiskMdp;

fn bench<T>(label: &str, runs: usize, mut f: impl FnMut() -> T) {
    let mut walls = Vec::new();
    let mut cpus = Vec::new();
    for _ in 0..runs {
        let (w, c) = (Instant::now(), cpu_seconds());
        std::hint::black_box(f());
        walls.push(w.elapsed().as_secs_f64());
        cpus.push(cpu_seconds() - c);
    }
    walls.sort_by(f64::total_cmp);
    cpus.sort_by(f64::total_cmp);
    #[expect(clippy::print_stdout, reason = "a benchmark reports on stdout")]
    {
        println!(
            "{label:<34} median {:>7.3} s wall {:>7.3} s CPU  (peak RSS so far {:.0} MB)",
            walls[runs / 2],
            cpus[runs / 2],
            peak_rss_mb()
        );
    }
}

fn main() {
    #[expect(clippy::print_stdout, reason = "a benchmark reports on stdout")]
    {
        println!("threads: {}", rayon::current_num_threads());
    }
    bench("pendulum solve (default, 11×21)", 3, || {
        let mdp = PendulumRiskMdp::new(ErrorModel::paper(ErrorGrid::Default));
        solve(&mdp, &CostAtoms::pendulum(), Keep::Top)
    });
    bench("DAA controller solve (hmax 300)", 5, || {
        Policy::solve(300.0)
    });
    let policy = Policy::solve(300.0);
    bench("DAA risk solve (hmax 300)", 5, || {
        solve(&DaaRiskMdp::new(&policy), &CostAtoms::daa(), Keep::All)
    });
}
