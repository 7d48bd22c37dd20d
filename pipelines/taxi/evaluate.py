"""Flies one estimator (or perfect perception) in closed loop over EPISODES episodes of STEPS
steps from starts uniform in |p| ≤ 8 m, |θ| ≤ 20°. Every model meets the same starts, gusts
and sensor noise (common random numbers: one seeded stream, drawn the same way whatever the
model estimates). Writes episodes.csv (a row per episode) and summary.json.

    python3 taxi/evaluate.py OUT (--model DIR | --perfect) --episodes N --steps T --seed S
"""

import argparse
import json
import os

import numpy as np

import camera
import dynamics
from estimator import Estimator

a = argparse.ArgumentParser()
a.add_argument("out")
a.add_argument("--model")
a.add_argument("--perfect", action="store_true")
a.add_argument("--episodes", type=int, required=True)
a.add_argument("--steps", type=int, required=True)
a.add_argument("--seed", type=int, required=True)
args = a.parse_args()

if args.perfect:
    design = {"design": "perfect perception"}
    estimate = None
else:
    with open(os.path.join(args.model, "train.json")) as f:
        design = json.load(f)
    model = Estimator.load(os.path.join(args.model, "model.npz"))
    estimate = model

rng = np.random.default_rng([args.seed, 31])
n = args.episodes
p = rng.uniform(-8.0, 8.0, n)
theta = rng.uniform(-20.0, 20.0, n)
failed = np.zeros(n, bool)
failed_at = np.full(n, -1)
max_abs_p = np.abs(p)
err_p = []
for t in range(args.steps):
    states = np.stack([p, theta], axis=1)
    images = camera.render(states, rng)
    est = states if estimate is None else estimate(images)
    gust = rng.choice(dynamics.GUSTS, size=n, p=dynamics.GUST_P)
    p2, theta2 = dynamics.step(p, theta, est[:, 0], est[:, 1], gust)
    now = dynamics.failed(p2) & ~failed
    failed_at[now] = t
    failed |= now
    flying = ~failed
    err_p.append(np.abs(est[flying, 0] - p[flying]))
    p = np.where(failed, p, p2)
    theta = np.where(failed, theta, theta2)
    max_abs_p = np.maximum(max_abs_p, np.minimum(np.abs(p2), 99.0))

with open(os.path.join(args.out, "episodes.csv"), "w") as f:
    f.write("episode,failed,failed_at_step,max_abs_p\n")
    for i in range(n):
        f.write(f"{i},{int(failed[i])},{failed_at[i]},{max_abs_p[i]:.4f}\n")
summary = dict(design)
summary.update(
    episodes=n, steps=args.steps, episode_seed=args.seed, failures=int(failed.sum()),
    failure_rate=float(failed.mean()), mean_abs_error_p=float(np.mean(np.concatenate(err_p))),
)
with open(os.path.join(args.out, "summary.json"), "w") as f:
    json.dump(summary, f, indent=1)
print(json.dumps(summary))
