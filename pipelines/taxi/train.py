"""Trains one estimator of (p, θ) from images of its data set's states.

    python3 taxi/train.py OUT --data uniform|risk --proposals DIR --accepted DIR --rho DIR
        --lam λ --images N --epochs E

`uniform` trains on the first N proposals, `risk` on the N states risk.accept kept. The loss
is the mean squared error of (p̂, θ̂) in units of (10 m, 30°), plus λ times the risk of the
error, ρ(s, ε̂ − ε) through pipe_risk's differentiable surrogate.
"""

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
import pipe_risk  # noqa: E402

import camera  # noqa: E402
from estimator import SCALE, Estimator  # noqa: E402

a = argparse.ArgumentParser()
a.add_argument("out")
for name in ("--data", "--proposals", "--accepted", "--rho"):
    a.add_argument(name, required=True)
a.add_argument("--lam", type=float, required=True)
a.add_argument("--images", type=int, required=True)
a.add_argument("--epochs", type=int, required=True)
args = a.parse_args()

if args.data == "uniform":
    states = np.load(os.path.join(args.proposals, "proposals.npy"))[: args.images]
elif args.data == "risk":
    states = np.load(os.path.join(args.accepted, "accepted.npy"))
else:
    sys.exit(f"--data is `{args.data}`: uniform or risk")
if len(states) < args.images:
    sys.exit(f"{len(states)} states for {args.images} images: make more proposals")
states = states[: args.images]
with open(os.path.join(args.proposals, "proposals.json")) as f:
    seed = json.load(f)["seed"]  # the trial: its images and initial weights
rng = np.random.default_rng([seed, 21])
x = camera.render(states, rng)
risk = pipe_risk.load(args.rho)
surrogate = pipe_risk.Surrogate(risk, states) if args.lam > 0 else None


def grad(rows, est):
    err = est - states[rows]
    g = 2.0 * err / SCALE**2
    if surrogate is not None:
        g = g + args.lam * surrogate.value_and_grad(err, rows)[1]
    return g


model = Estimator(x.shape[1], 16, rng)
model.fit(x, grad, epochs=args.epochs, batch=32, lr=3e-3, rng=rng)
model.save(os.path.join(args.out, "model.npz"))
err = model(x) - states
info = {
    "data": args.data, "lambda": args.lam, "seed": seed, "images": args.images,
    "epochs": args.epochs, "alpha": risk.alpha,
    "train_rmse_p": float(np.sqrt(np.mean(err[:, 0] ** 2))),
    "train_rmse_theta": float(np.sqrt(np.mean(err[:, 1] ** 2))),
    "mean_abs_p": float(np.mean(np.abs(states[:, 0]))),
}
with open(os.path.join(args.out, "train.json"), "w") as f:
    json.dump(info, f, indent=1)
print(json.dumps(info))
