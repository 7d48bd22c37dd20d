"""Writes the taxiing task's risk MDP in pipe's file format (README, "Risk-driven design for
your own system"): the state grid (p, θ), the error grid (ε_p, ε_θ) with a Gaussian error
model, and every transition over HORIZON steps, three gusts each. Leaving the runway ends
with cost 1; at the end of the horizon the cost is (|p| / HALF_WIDTH)².

    python3 taxi/mdp.py OUT
"""

import json
import os
import sys

import numpy as np

import dynamics
from space import HALF_WIDTH, THETA_MAX

HORIZON = 10  # steps (5 s)
P_CUTS = np.linspace(-HALF_WIDTH, HALF_WIDTH, 21)
THETA_CUTS = np.linspace(-THETA_MAX, THETA_MAX, 13)
EP_CUTS = np.linspace(-9.0, 9.0, 7)
ETH_CUTS = np.linspace(-18.0, 18.0, 7)
SIGMA = (4.0, 9.0)  # the design-time error model: ε ~ N(0, diag(SIGMA²)) on the grid


def main(out):
    os.makedirs(os.path.join(out, "transitions"), exist_ok=True)
    # Vertices, first dimension fastest.
    th, p = np.meshgrid(THETA_CUTS, P_CUTS, indexing="ij")
    p, th = p.ravel(), th.ravel()
    eth, ep = np.meshgrid(ETH_CUTS, EP_CUTS, indexing="ij")
    ep, eth = ep.ravel(), eth.ravel()
    S, M, G = len(p), len(ep), len(dynamics.GUSTS)
    density = np.exp(-0.5 * ((ep / SIGMA[0]) ** 2 + (eth / SIGMA[1]) ** 2))
    np.save(os.path.join(out, "error_model.npy"), np.tile(density / density.sum(), (S, 1)))

    # Layer 0: the horizon's end, one terminal row per (state, error).
    s0, m0 = np.meshgrid(np.arange(S), np.arange(M), indexing="ij")
    s0, m0 = s0.ravel(), m0.ravel()
    end = dict(
        layer=np.zeros(S * M, np.int64), state=s0, error=m0, prob=np.ones(S * M),
        terminal=np.ones(S * M, bool), cost=(np.abs(p[s0]) / HALF_WIDTH) ** 2,
        x0=np.full(S * M, np.nan), x1=np.full(S * M, np.nan),
    )
    # Layers 1..HORIZON: one row per gust, in the order (layer, state, error, gust).
    s, m, g = (a.ravel() for a in np.meshgrid(np.arange(S), np.arange(M), np.arange(G), indexing="ij"))
    p2, th2 = dynamics.step(p[s], th[s], p[s] + ep[m], th[s] + eth[m], dynamics.GUSTS[g])
    off = dynamics.failed(p2)
    one = dict(
        state=s, error=m, prob=dynamics.GUST_P[g], terminal=off,
        cost=np.where(off, 1.0, np.nan), x0=np.where(off, np.nan, p2), x1=np.where(off, np.nan, th2),
    )
    columns = {k: [v] for k, v in end.items()}
    for layer in range(1, HORIZON + 1):
        columns["layer"].append(np.full(len(s), layer, np.int64))
        for k, v in one.items():
            columns[k].append(v)
    for k, parts in columns.items():
        np.save(os.path.join(out, "transitions", f"{k}.npy"), np.concatenate(parts))

    spec = {
        "format": 1,
        "state": [
            {"name": "p", "unit": "m", "cuts": P_CUTS.tolist()},
            {"name": "theta", "unit": "deg", "cuts": THETA_CUTS.tolist()},
        ],
        "error": [
            {"name": "eps_p", "unit": "m", "cuts": EP_CUTS.tolist()},
            {"name": "eps_theta", "unit": "deg", "cuts": ETH_CUTS.tolist()},
        ],
        "layers": HORIZON + 1,
        "atoms": {"min": 0.0, "max": 1.0, "count": 11},
        "cost": f"1 on leaving the runway within {HORIZON} steps, else (|p|/{HALF_WIDTH:g})² at the end",
    }
    with open(os.path.join(out, "mdp.json"), "w") as f:
        json.dump(spec, f, indent=1)
    print(f"{S} states × {M} errors × {HORIZON + 1} layers: {sum(len(x) for x in columns['prob'])} transitions")


if __name__ == "__main__":
    main(sys.argv[1])
