# Detect and avoid with perception in the loop (spec §4–§5): the paper's baseline end to end.
# The controllers (hmax 300 for the risk tables, 500 for evaluation), the risk tables, the
# synthetic camera's world, the 1000-image FOV-uniform validation set shared by every model,
# 3 baseline trials (each with its own 10 000-image FOV-uniform data set and init seed),
# precision/recall of each, each flown on the same 1000 encounters in closed loop, the three
# reference perceptions, and the report.
#   pipe run pipelines/daa.yaml     # report under reports/daa/report/
# The world's parameters are frozen at their calibrated defaults (README, "Calibration").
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

  world:
    kind: daa.world
    params: { seed: 1 }
  validation:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: 1000, seed: 7 }
  data:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: 10000 }
    matrix: { seed: &trials [1, 2, 3] }
  baseline:
    kind: daa.train
    inputs: { world: world, data: data }
    params: { epochs: 5, batch_size: 32 }
    matrix: { seed: *trials }
  scores:
    kind: daa.precision_recall
    inputs: { world: world, model: baseline, data: validation }

  encounters:
    kind: daa.encounters
    params: { count: 1000, seed: 13 }
  loop:
    kind: daa.simulate
    inputs: { encounters: encounters, controller: controller, model: baseline, world: world }
  references:
    kind: daa.simulate
    inputs: { encounters: encounters, controller: controller }
    matrix:
      include:
        - { reference: none, detect_seed: 1 }
        - { reference: perfect, detect_seed: 1 }
        - { reference: bernoulli, detect_seed: 1 }
        - { reference: bernoulli, detect_seed: 2 }
        - { reference: bernoulli, detect_seed: 3 }

  report:
    kind: daa.report
    inputs:
      scores: scores
      loops: loop
      references: references
      world: world
      examples: validation
      model: baseline
