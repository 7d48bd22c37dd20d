//! The pendulum design loop's hot paths, each alone on one libtorch thread: rendering a
//! 10 000-sample training set, one training epoch on it (batch 1024) with the MSE, with the
//! risk-sensitive loss through the table lookup (17 × 17 nominal tables) and through the NN
//! surrogate, and 100 evaluation episodes of 500 steps (50 000 observations rendered with
//! σ = 0.5 noise and perceived), inference batched across the episodes and, for the
//! ratio, one observation at a time. Evaluation episodes steer by the true state so every
//! episode runs its full 500 steps whatever the network predicts.
//!
//! Run: `cargo bench --bench pendulum`.

#[path = "../../../tests/benches/clock.rs"]
mod clock;
use clock::bench;

use pipe::systems::pendulum::controller::control;
use pipe::systems::pendulum::dataset::{render, uniform_state};
use pipe::systems::pendulum::dynamics::{Step, step};
use pipe::systems::pendulum::episode::{episode_rngs, initial_states, run_episodes};
use pipe::systems::pendulum::error_model::{ErrorGrid, ErrorModel};
use pipe::systems::pendulum::risk_function::PendulumRisk;
use pipe::systems::pendulum::risk_mdp::PendulumRiskMdp;
use pipe_torch::learn::perception::{Perception, RiskLoss, TrainOptions};
use pipe_torch::learn::risk_lookup::RiskLookup;
use pipe_torch::learn::risk_surrogate::Surrogate;
use pipe_torch::learn::threads::use_threads;
use rand::SeedableRng as _;

fn main() {
    use_threads(1);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let states: Vec<[f64; 2]> = (0..10_000).map(|_| uniform_state(&mut rng, 1.0)).collect();
    bench("render 10 000 observations (σ 0.5)", 3, || {
        render(states.clone(), 0.5, &mut rng)
    });
    let data = render(states, 0.5, &mut rng);

    let risk = PendulumRisk::solve(&PendulumRiskMdp::new(
        ErrorModel::new(ErrorGrid::Nominal, 0.2, 0.5).unwrap(),
    ));
    let lookup = RiskLookup::new(&risk.vertex_cuts(), &risk.vertex_table(0.0)).unwrap();
    let surrogate = Surrogate::new(1);

    let one = TrainOptions {
        epochs: 1,
        batch_size: 1024,
        lr: 1e-3,
    };
    let mut net = Perception::new(1);
    bench("1 epoch, 10 000 samples, MSE", 5, || {
        net.train(&data.observations, &data.states, &one, None, |_, _| {})
            .unwrap()
    });
    let table = RiskLoss {
        term: &lookup,
        lambda: 1.0,
    };
    bench("1 epoch, MSE + ρ (table lookup)", 5, || {
        net.train(
            &data.observations,
            &data.states,
            &one,
            Some(&table),
            |_, _| {},
        )
        .unwrap()
    });
    let nn = RiskLoss {
        term: &surrogate,
        lambda: 1.0,
    };
    bench("1 epoch, MSE + ρ (NN surrogate)", 5, || {
        net.train(&data.observations, &data.states, &one, Some(&nn), |_, _| {})
            .unwrap()
    });

    let episodes = |batched: bool| {
        let mut rngs = episode_rngs(7, 100);
        let starts = initial_states(&mut rngs);
        let mut truth = starts.clone();
        run_episodes(&starts, 500, 0.5, &mut rngs, |obs| {
            if batched {
                std::hint::black_box(net.predict(obs).unwrap());
            } else {
                for o in obs {
                    std::hint::black_box(net.predict(std::slice::from_ref(o)).unwrap());
                }
            }
            let out = truth.iter().map(|s| (s[0], s[1])).collect();
            for s in &mut truth {
                if let Step::Next(n) = step(*s, control(s[0], s[1])) {
                    *s = n;
                }
            }
            out
        })
    };
    assert!(
        episodes(true).iter().all(|&r| r == 500),
        "true-state steering never fails"
    );
    bench("100 episodes × 500 steps, batched", 3, || episodes(true));
    bench("100 episodes × 500 steps, one by one", 3, || {
        episodes(false)
    });
}
