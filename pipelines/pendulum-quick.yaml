# The shape of pipelines/pendulum.yaml (Table 1, both columns) with small budgets: 2
# trials, α ∈ {0, 0.5}, small training sets and short training, 20 evaluation episodes.
# A smoke test of the whole chain in a few minutes on 2 cores; its numbers are not the
# paper's experiment.
#   pipe run pipelines/pendulum-quick.yaml   # report under reports/pendulum-quick/report/
# Resources (for `--executor slurm`; no key): see pipelines/pendulum.yaml.
version: 1
stages:
  tables:
    kind: pendulum.risk_solve
    resources: { memory: 1G, time: 5m }
    params: { error_grid: default }
  tables_nominal:
    kind: pendulum.risk_solve
    resources: { memory: 1G, time: 5m }
    params: { error_grid: nominal }
  risk_function:
    kind: pendulum.risk_function
    inputs: { tables: tables_nominal }
    matrix: { alpha: &alphas [0, 0.5] }

  # Risk loss (H1)
  loss_data:
    kind: pendulum.dataset
    params: { samples: 2000, pixel_noise: 0.5 }
    matrix: { seed: &trials [1, 2] }
  loss_baseline:
    kind: pendulum.train
    resources: { memory: 1G, time: 5m }
    inputs: { data: loss_data }
    params: { epochs: 40, batch_size: 256 }
    matrix: { seed: *trials }
  loss_risk:
    kind: pendulum.train
    resources: { memory: 1G, time: 5m }
    inputs: { data: loss_data, risk: risk_function }
    params: { epochs: 40, batch_size: 256, lambda: 1.0 }
    matrix: { seed: *trials }
  loss_baseline_eval:
    kind: pendulum.evaluate
    inputs: { model: loss_baseline }
    params: &loss_eval { episodes: 20, max_steps: 500, pixel_noise: 0.5, episode_seed: 2022 }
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
    resources: { memory: 1G, time: 5m }
    inputs: { data: data_uniform }
    params: { epochs: 40, batch_size: 10 }
    matrix: { seed: *trials }
  data_designs:
    kind: pendulum.train
    resources: { memory: 1G, time: 5m }
    inputs: { data: data_risk }
    params: { epochs: 40, batch_size: 10 }
    matrix: { seed: *trials }
  data_baseline_eval:
    kind: pendulum.evaluate
    inputs: { model: data_baseline }
    params: &data_eval { episodes: 20, max_steps: 500, episode_seed: 2022 }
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
