"""The aircraft on the ground and its controller. Each step of DT s at ground speed V:
p' = p + V·DT·sin θ; the heading rate ω = clip(−K_P·p̂ − K_TH·θ̂, ±OMEGA_MAX) from the
*estimates*; θ' = clip(θ + DT·ω + g, ±THETA_MAX) with a gust g ∈ {−GUST, 0, +GUST}
(probabilities 0.25, 0.5, 0.25)."""

import numpy as np

from space import HALF_WIDTH, THETA_MAX

V = 10.0  # m/s
DT = 0.5  # s
K_P = 2.0  # deg/s per m
K_TH = 0.5  # 1/s
OMEGA_MAX = 8.0  # deg/s
GUSTS = np.array([-1.0, 0.0, 1.0])  # deg per step
GUST_P = np.array([0.25, 0.5, 0.25])


def step(p, theta, p_hat, theta_hat, gust):
    """One step under the controller fed the estimates (arrays broadcast)."""
    omega = np.clip(-K_P * p_hat - K_TH * theta_hat, -OMEGA_MAX, OMEGA_MAX)
    p2 = p + V * DT * np.sin(np.radians(theta))
    theta2 = np.clip(theta + DT * omega + gust, -THETA_MAX, THETA_MAX)
    return p2, theta2


def failed(p):
    """Off the runway."""
    return np.abs(p) > HALF_WIDTH
