# Table 1 of the paper: risk-driven perception for the image-based inverted pendulum
# (spec §2.15–2.16), both columns, the baseline and five α values, 5 trials each.
#   pipe run pipelines/pendulum.yaml       # report under reports/pendulum/report/
#   pipe report pipelines/pendulum.yaml    # rebuild the report from the cache alone
# Add an α to `alphas` and only the stages for that α (and the report) run.
#
# Risk loss: per trial one set of 10 000 uniform states rendered with σ = 0.5 pixel noise,
# shared by the MSE baseline and every α; the risk term is ρ_α from the 17 × 17
# "nominal noise assumption" tables; 400 epochs, batch 1024; evaluated with fresh σ = 0.5
# noise at every step. Risk data: per trial and α 50 clean images, uniform (baseline) or
# rejection-sampled by w_α with baseline 0.05 on the default 11 × 21 tables; MSE, 100
# epochs (the authors' code; the paper says 200), batch 10; evaluated on clean images.
# Every evaluation uses the same 100 episodes (episode_seed).
# Resources (for `--executor slurm`; none of them joins a key): pendulum-quick measured
# 0.2-0.6 GiB per instance on a 2-core AMD EPYC, this file's trainings 33-43 s each under the
# default pin; asked with margin.
version: 1
stages:
  tables:
    kind: pendulum.risk_solve
    resources: { memory: 2G, time: 10m }
    params: { error_grid: default }
  tables_nominal:
    kind: pendulum.risk_solve
    resources: { memory: 2G, time: 10m }
    params: { error_grid: nominal }
  risk_function:
    kind: pendulum.risk_function
    inputs: { tables: tables_nominal }
    matrix: { alpha: &alphas [0, 0.2, 0.5, 0.8, 0.99] }

  # Risk loss (H1)
  loss_data:
    kind: pendulum.dataset
    params: { samples: 10000, pixel_noise: 0.5 }
    matrix: { seed: &trials [1, 2, 3, 4, 5] }
  loss_baseline:
    kind: pendulum.train
    resources: { memory: 1G, time: 10m }
    inputs: { data: loss_data }
    params: { epochs: 400, batch_size: 1024 }
    matrix: { seed: *trials }
  loss_risk:
    kind: pendulum.train
    resources: { memory: 1G, time: 10m }
    inputs: { data: loss_data, risk: risk_function }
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

  # Risk data (H2)
  data_uniform:
    kind: pendulum.dataset
    params: { samples: 50 }
    matrix: { seed: *trials }
  data_risk:
    kind: pendulum.risk_dataset
    inputs: { tables: tables }
    params: { samples: 50, baseline: 0.05 }
    matrix: { alpha: *alphas, seed: *trials }
  data_baseline:
    kind: pendulum.train
    resources: { memory: 1G, time: 10m }
    inputs: { data: data_uniform }
    params: { epochs: 100, batch_size: 10 }
    matrix: { seed: *trials }
  data_designs:
    kind: pendulum.train
    resources: { memory: 1G, time: 10m }
    inputs: { data: data_risk }
    params: { epochs: 100, batch_size: 10 }
    matrix: { seed: *trials }
  data_baseline_eval:
    kind: pendulum.evaluate
    inputs: { model: data_baseline }
    params: &data_eval { episodes: 100, max_steps: 500, episode_seed: 2022 }
  data_designs_eval:
    kind: pendulum.evaluate
    inputs: { model: data_designs }
    params: *data_eval

  report:
    kind: pendulum.report
    inputs:
      risk_loss_baseline: loss_baseline_eval
      risk_loss: loss_risk_eval
      risk_data_baseline: data_baseline_eval
      risk_data: data_designs_eval
