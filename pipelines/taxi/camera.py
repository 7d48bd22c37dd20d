"""The camera: a ROWS × COLS grayscale image of the runway ahead (its centre line and both
edges, blurred with distance) with Gaussian sensor noise of NOISE."""

import numpy as np

from space import HALF_WIDTH

ROWS, COLS = 12, 24
DEPTHS = np.linspace(8.0, 40.0, ROWS)  # m ahead of each row
LATERAL = 0.6  # half-width of the view per metre ahead
NOISE = 0.5


def render(states, rng):
    """Images (n, ROWS·COLS) of states (n, 2), with sensor noise drawn from rng."""
    p = states[:, 0][:, None, None]
    t = np.tan(np.radians(states[:, 1]))[:, None, None]
    d = DEPTHS[None, :, None]
    centre = -p - d * t  # the centre line's lateral offset at depth d
    cols = np.linspace(-LATERAL, LATERAL, COLS)[None, None, :] * d
    img = np.full(np.broadcast_shapes(centre.shape, cols.shape), 0.25)
    for offset, brightness, width in ((0.0, 1.0, 0.6), (-HALF_WIDTH, 0.7, 0.9), (HALF_WIDTH, 0.7, 0.9)):
        img += brightness * np.exp(-0.5 * ((cols - centre - offset) / (width + 0.02 * d)) ** 2)
    img += NOISE * rng.standard_normal(img.shape)
    return img.reshape(len(states), ROWS * COLS)
