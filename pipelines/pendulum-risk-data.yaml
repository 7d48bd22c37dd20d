# The risk-data column of Table 1 (spec §2.16) with 20 trials instead of 5: 50 clean images
# per trial and design, uniform or rejection-sampled by w_α, MSE, 100 epochs, batch 10, the
# same 100 evaluation episodes for every network. Five trials of 50 samples give standard
# errors of 60–100 steps (results are nearly bimodal: 500 or an early failure), so this
# pipeline checks the column's direction with four times the trials (about 75 s on 2 cores).
#   pipe run pipelines/pendulum-risk-data.yaml   # report under reports/pendulum-risk-data/
version: 1
stages:
  tables:
    kind: pendulum.risk_solve
    params: { error_grid: default }
  data_uniform:
    kind: pendulum.dataset
    params: { samples: 50 }
    matrix: { seed: &trials [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20] }
  data_risk:
    kind: pendulum.risk_dataset
    inputs: { tables: tables }
    params: { samples: 50, baseline: 0.05 }
    matrix: { alpha: &alphas [0, 0.2, 0.5, 0.8, 0.99], seed: *trials }
  data_baseline:
    kind: pendulum.train
    inputs: { data: data_uniform }
    params: { epochs: 100, batch_size: 10 }
    matrix: { seed: *trials }
  data_designs:
    kind: pendulum.train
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
      risk_data_baseline: data_baseline_eval
      risk_data: data_designs_eval
