# The risk functions of both systems, and the data behind the paper's risk figures:
# pendulum ρ_α slices and weight maps (figs. pend_cvar_slices, pend_risk_weights), the DAA
# policy slice (daa_pol), detection model (daa_em) and weight map (daa_rw).
#   pipe run pipelines/risk-tables.yaml     # figures under reports/risk-tables/
# A new α is one more value below: only its cheap `pendulum_maps` instance runs.
version: 1
stages:
  pendulum_solve:
    kind: pendulum.risk_solve
    params: { error_grid: default }
  pendulum_maps:
    kind: pendulum.risk_maps
    inputs: { tables: pendulum_solve }
    matrix: { alpha: [0, 0.2, 0.5] }
  daa_controller:
    kind: daa.controller
    params: { hmax: 300 }
  daa_solve:
    kind: daa.risk_solve
    inputs: { controller: daa_controller }
  daa_detection:
    kind: daa.detection_map
    params: { hmax: 500, resolution: 101 }
  daa_weights:
    kind: daa.risk_weights
    inputs: { controller: daa_controller, tables: daa_solve }
    params: { episodes: 10000, seed: 1 }
