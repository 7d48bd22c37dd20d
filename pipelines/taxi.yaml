# Risk-driven design of a third system, with no Rust of its own: a TaxiNet-like runway
# taxiing task in numpy (taxi/*.py). The MDP is written as files by taxi/mdp.py and solved
# by the built-in risk kinds; Python trains a small camera-based estimator of the
# cross-track and heading errors on uniform data and on risk-driven data (and with a
# risk-weighted loss), and flies each in closed loop on common random numbers.
#   pipe run pipelines/taxi.yaml       # report under reports/taxi/report/
# Editing a script reruns what reads it: taxi/dynamics.py the MDP, the solve and everything
# after it (the proposals do not read it); taxi/camera.py the trainings and evaluations.
version: 1
stages:
  mdp:
    kind: command
    deps: { code: taxi/mdp.py, dynamics: taxi/dynamics.py, space: taxi/space.py }
    params:
      argv: [python3, "{deps.code}", "{out}"]
      outputs: [mdp.json, error_model.npy, transitions/prob.npy]
  risk:
    kind: risk.mdp_solve
    inputs: { mdp: mdp }
  rho:
    kind: risk.export
    inputs: { tables: risk }
    params: { alpha: 0.5 }

  proposals:
    kind: command
    deps: { code: taxi/proposals.py, space: taxi/space.py }
    matrix: { vars.seed: [1, 2, 3, 4, 5] }
    params:
      argv: [python3, "{deps.code}", "{out}", "{vars.seed}", "40000"]
      outputs: [proposals.npy]
  risk_data:
    kind: risk.accept
    inputs: { tables: risk, proposals: proposals }
    params: { count: 2000, seed: 1, baseline: 0.05, alpha: 0.5 }

  train:
    kind: command
    deps:
      code: taxi/train.py
      camera: taxi/camera.py
      estimator: taxi/estimator.py
      space: taxi/space.py
      risk_lib: ../python/pipe_risk.py
    inputs: { proposals: proposals, accepted: risk_data, rho: rho }
    matrix: { vars.data: [uniform, risk], vars.lambda: [0, 1] }
    params:
      argv: [python3, "{deps.code}", "{out}", --data, "{vars.data}", --proposals, "{inputs.proposals}",
             --accepted, "{inputs.accepted}", --rho, "{inputs.rho}", --lam, "{vars.lambda}",
             --images, "2000", --epochs, "30"]
      outputs: [model.npz, train.json]

  evaluate:
    kind: command
    deps:
      code: taxi/evaluate.py
      dynamics: taxi/dynamics.py
      camera: taxi/camera.py
      estimator: taxi/estimator.py
      space: taxi/space.py
    inputs: { model: train }
    params:
      argv: [python3, "{deps.code}", "{out}", --model, "{inputs.model}", --episodes, "2000", --steps, "40", --seed, "7"]
      outputs: [episodes.csv, summary.json]
  perfect:
    kind: command
    deps: { code: taxi/evaluate.py, dynamics: taxi/dynamics.py, camera: taxi/camera.py, estimator: taxi/estimator.py, space: taxi/space.py }
    params:
      argv: [python3, "{deps.code}", "{out}", --perfect, --episodes, "2000", --steps, "40", --seed, "7"]
      outputs: [episodes.csv, summary.json]

  summary:
    kind: command
    deps: { code: taxi/report.py }
    inputs: { runs: { gather: evaluate }, perfect: perfect }
    params:
      argv: [python3, "{deps.code}", "{out}", "{inputs.runs}", "{inputs.perfect}"]
      outputs: [designs.csv, paired.csv, references.csv, failures.svg, index.html, README.md]
  report:
    kind: table.parquet
    publish: true
    inputs: { tables: summary }
