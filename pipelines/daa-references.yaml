# The closed loop's reference perceptions on the paper's 1000 encounters (spec §5.9): no
# alerts, perfect perception, and i.i.d. Bernoulli detections from the §3.7 error model
# (three detection seeds), all under the evaluation controller (hmax 500) and meeting the
# same encounters with the same vertical noise.
#   pipe run pipelines/daa-references.yaml     # NMAC counts in each instance's summary.json
version: 1
stages:
  controller:
    kind: daa.controller
    params: { hmax: 500 }
  encounters:
    kind: daa.encounters
    params: { count: 1000, seed: 13 }
  references:
    kind: daa.simulate
    publish: true
    inputs: { encounters: encounters, controller: controller }
    matrix:
      include:
        - { reference: none, detect_seed: 1 }
        - { reference: perfect, detect_seed: 1 }
        - { reference: bernoulli, detect_seed: 1 }
        - { reference: bernoulli, detect_seed: 2 }
        - { reference: bernoulli, detect_seed: 3 }
