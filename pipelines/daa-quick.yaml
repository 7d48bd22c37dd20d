# The shape of pipelines/daa.yaml with small budgets: a 160×96 world, 2 trials of 96
# training images × 2 epochs, 40 validation images, 30 encounters, and the references on
# the same 30 encounters. A smoke test of the whole chain in well under a minute on 2 cores;
# its numbers are not the paper's experiment.
#   pipe run pipelines/daa-quick.yaml     # report under reports/daa-quick/report/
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
    params: { seed: 1, params: { width: 160, height: 96 } }
  validation:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: 40, seed: 7 }
  data:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: 96 }
    matrix: { seed: &trials [1, 2] }
  baseline:
    kind: daa.train
    inputs: { world: world, data: data }
    params: { epochs: 2, batch_size: 16 }
    matrix: { seed: *trials }
  scores:
    kind: daa.precision_recall
    inputs: { world: world, model: baseline, data: validation }

  encounters:
    kind: daa.encounters
    params: { count: 30, seed: 13 }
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
