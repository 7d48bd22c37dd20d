# The risk-loss column of Table 1 (spec §2.15) with the paper's risk term: the 4 → 64 → 1
# NN surrogate of ρ_α (§2.12, 200 epochs on every grid point of the 17 × 17 tables) instead
# of the multilinear table lookup of pipelines/pendulum.yaml. Same data, seeds, training and
# evaluation, so the datasets and baselines are shared with that pipeline's cache.
#   pipe run pipelines/pendulum-surrogate.yaml   # report under reports/pendulum-surrogate/
version: 1
stages:
  tables_nominal:
    kind: pendulum.risk_solve
    params: { error_grid: nominal }
  risk_function:
    kind: pendulum.risk_function
    inputs: { tables: tables_nominal }
    matrix: { alpha: &alphas [0, 0.2, 0.5, 0.8, 0.99] }
  risk_surrogate:
    kind: pendulum.risk_surrogate
    inputs: { risk: risk_function }
    params: { epochs: 200, batch_size: 1024, seed: 1 }

  # Risk loss (H1)
  loss_data:
    kind: pendulum.dataset
    params: { samples: 10000, pixel_noise: 0.5 }
    matrix: { seed: &trials [1, 2, 3, 4, 5] }
  loss_baseline:
    kind: pendulum.train
    inputs: { data: loss_data }
    params: { epochs: 400, batch_size: 1024 }
    matrix: { seed: *trials }
  loss_risk:
    kind: pendulum.train
    inputs: { data: loss_data, risk: risk_surrogate }
    params: { epochs: 400, batch_size: 1024, lambda: 1.0 }
    matrix: { seed: *trials }
  loss_baseline_eval:
    kind: pendulum.evaluate
    inputs: { model: loss_baseline }
    params: &loss_eval { episodes: 100, max_steps: 500, pixel_noise: 0.5, episode_seed: 2022 }
  loss_risk_eval:
    kind: pendulum.evaluate
    inputs: { model: loss_risk }
    params: *loss_eval

  report:
    kind: pendulum.report
    inputs:
      risk_loss_baseline: loss_baseline_eval
      risk_loss: loss_risk_eval
