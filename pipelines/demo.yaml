# A small demo of the engine: noisy samples of a sine, MLPs fitted to them with libtorch
# over a sweep of widths and seeds, and a table gathering every fit.
#   pipe run pipelines/demo.yaml        # a second run is fully cached
#   pipe plan pipelines/demo.yaml --set samples.noise=0.2
version: 1
stages:
  samples:
    kind: demo.samples
    params: { n: 400, noise: 0.1, seed: 1 }
  fit:
    kind: demo.fit
    inputs: { samples: samples }
    params: { epochs: 300, lr: 0.01 }
    matrix:
      hidden: [8, 32]
      seed: [1, 2, 3]
  summary:
    kind: demo.summary
    inputs: { fits: fit }
