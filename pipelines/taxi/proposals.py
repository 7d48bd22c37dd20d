"""Uniform states over the task's state space, the proposals of both data sets: the first
rows are the uniform training set, and risk.accept draws the risk-driven one from them.

    python3 taxi/proposals.py OUT SEED COUNT
"""

import json
import os
import sys

import numpy as np

from space import uniform_states

out, seed, count = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
np.save(os.path.join(out, "proposals.npy"), uniform_states(count, np.random.default_rng([seed, 11])))
with open(os.path.join(out, "proposals.json"), "w") as f:
    json.dump({"seed": seed, "count": count}, f)
