# Detect and avoid with perception in the loop (spec §3.8–§3.11, §4–§5): the paper's four
# designs end to end. The controllers (hmax 300 for the risk tables, 500 for evaluation),
# both risk tables and the latent ḣ/a_prev weights of the design tables; the synthetic
# camera's world; per trial (3) a 10 000-image FOV-uniform data set and a 10 000-image
# risk-driven one (§3.9), each image labelled with its risks (§3.10); one detector per
# (data, λ, trial): λ = 0 on FOV data is the baseline, λ > 0 the risk loss (§3.11), the risk
# data alone, and both. Every model is scored on the same 1000 validation images and flown on
# the same 1000 encounters in blocks of 100 (each step's risk kept for the CDF of §5.7),
# beside the reference perceptions; the first baseline's detections refit the error model
# (§3.7); the report compares all of it with the paper.
#   pipe run pipelines/daa.yaml     # report under reports/daa/report/
# More λ: add values to `lambda` (only the new trainings, their evaluations and the report
# run). More encounters: raise `range` of `encounters` (only the new blocks run).
# The world's parameters are frozen at their calibrated defaults (README, "Calibration").
# Resources (for `--executor slurm`, and `time` orders the local queue, the longest chains
# first; none of them joins a key): measured on a 2-core AMD EPYC
# under the default pin, one instance at a time — a detector 1.0 GiB and 388-741 s, the
# error model 2.4 GiB and 116 s, a closed-loop block 22 s, scores 11 s; asked with margin.
version: 1
stages:
  controller_300:
    kind: daa.controller
    params: { hmax: 300 }
  controller:
    kind: daa.controller
    params: { hmax: 500 }
  risk_tables_300:
    kind: daa.risk_solve
    inputs: { controller: controller_300 }
  risk_tables:
    kind: daa.risk_solve
    inputs: { controller: controller }
  risk_weights_300:
    kind: daa.risk_weights
    inputs: { controller: controller_300, tables: risk_tables_300 }
    params: { episodes: 10000, seed: 1 }

  world:
    kind: daa.world
    params: { seed: 1 }
  validation:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: 1000, seed: 7 }
  data:
    kind: daa.dataset
    inputs:
      { world: world, controller: controller_300, tables: risk_tables_300, weights: risk_weights_300 }
    params: { size: 10000 }
    matrix: { sampler: [fov, risk], seed: &trials [1, 2, 3] }
  risk_labels:
    kind: daa.risk_labels
    inputs:
      { data: data, controller: controller_300, tables: risk_tables_300, weights: risk_weights_300 }
  detector:
    kind: daa.train
    resources: { memory: 3G, time: 30m }
    # resources: { gpu: true, memory: 3G, time: 30m }   # a GPU partition: device: cuda
    inputs: { world: world, data: data, risk: risk_labels }
    params: { epochs: 5, batch_size: 32 }
    matrix: { seed: *trials, lambda: [0, 0.1] }
  scores:
    kind: daa.precision_recall
    resources: { memory: 2G, time: 10m }
    inputs: { world: world, model: detector, data: validation }

  encounters:
    kind: daa.encounters
    params: { count: 100, seed: 13 }
    matrix: { block: { range: 10 } }
  loop:
    kind: daa.simulate
    resources: { memory: 2G, time: 10m }
    inputs:
      { encounters: encounters, controller: controller, tables: risk_tables, model: detector, world: world }
  references:
    kind: daa.simulate
    resources: { memory: 2G, time: 10m }
    inputs: { encounters: encounters, controller: controller, tables: risk_tables }
    matrix:
      include:
        - { reference: none, detect_seed: 1 }
        - { reference: perfect, detect_seed: 1 }
        - { reference: bernoulli, detect_seed: 1 }
        - { reference: bernoulli, detect_seed: 2 }
        - { reference: bernoulli, detect_seed: 3 }

  state_data:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: state, size: 10000, seed: 21 }
  error_model:
    kind: daa.error_model
    resources: { memory: 4G, time: 20m }
    inputs:
      world: world
      model: { pick: detector, where: { sampler: fov, lambda: 0, seed: 1 } }
      data: state_data

  # The design risk tables solved with the refit instead of the authors' p_detect (not used
  # by the designs above, which follow the paper; compare with risk_tables_300).
  risk_tables_refit:
    kind: daa.risk_solve
    inputs: { controller: controller_300, error_model: error_model }

  report:
    kind: daa.report
    inputs:
      scores: scores
      loops: loop
      references: references
      world: world
      examples: validation
      model: { pick: detector, where: { sampler: fov, lambda: 0, seed: 1 } }
      error_model: error_model
