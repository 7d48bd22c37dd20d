"""The taxiing task's state space: cross-track error p (m, + right of the centre line) and
heading error θ (deg, + to the right). Leaving the runway (|p| > HALF_WIDTH) fails."""

import numpy as np

HALF_WIDTH = 10.0  # m
THETA_MAX = 30.0  # deg


def uniform_states(n, rng):
    """n states uniform over the runway and the heading range, shape (n, 2)."""
    return np.stack(
        [rng.uniform(-HALF_WIDTH, HALF_WIDTH, n), rng.uniform(-THETA_MAX, THETA_MAX, n)], axis=1
    )
