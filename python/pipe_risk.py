"""Read what pipe's risk kinds write, with numpy alone.

    import pipe_risk
    risk = pipe_risk.load("path/to/risk.export/output")
    risk.rho            # ndarray (S, M): ρ_α at every (state vertex, error vertex)
    risk.weight         # ndarray (S,): the risk weight w(s)
    risk.state_point(s) # the coordinates of state vertex s
    risk.rho_at(state, error)         # ρ at any point: needs `distributions: true`
    risk.rho_at(state, error, alpha)  # at another α, from the same distributions
    pipe_risk.Surrogate(risk, states).value_and_grad(errors)  # a risk term for a loss

A vertex index runs the first dimension fastest (as pipe's grids). ρ at a point is the
CVaR of the *mixture* of the distributions at its interpolation vertices (multilinear
weights, coordinates clamped to the grid), never an interpolation of ρ values: so
`rho_at` needs the distributions and gives what pipe gives, to rounding.
"""

import json
import os

import numpy as np


def _interpolants(cuts, x):
    """(indices, weights) of the multilinear interpolation of point x on a grid."""
    index, weight = [0], [1.0]
    stride = 1
    for c, xd in zip(cuts, x):
        c = np.asarray(c, dtype=float)
        n = len(c)
        if xd <= c[0]:
            lo, w_lo, hi = 0, 1.0, None
        elif xd >= c[-1]:
            lo, w_lo, hi = n - 1, 1.0, None
        else:
            i = int(np.searchsorted(c, xd, side="left"))
            if c[i] == xd:
                lo, w_lo, hi = i, 1.0, None
            else:
                lo, w_lo, hi = i - 1, 1.0 - (xd - c[i - 1]) / (c[i] - c[i - 1]), i
        if hi is None:
            index = [k + lo * stride for k in index]
        else:
            index = [k + lo * stride for k in index] + [k + hi * stride for k in index]
            weight = [w * w_lo for w in weight] + [w * (1.0 - w_lo) for w in weight]
        stride *= n
    return index, weight


def cvar(atoms, w, alpha):
    """CVaR_α of weights w over increasing atoms, by pipe's rule (spec §1.5)."""
    atoms = np.asarray(atoms, dtype=float)
    w = np.asarray(w, dtype=float)
    if alpha == 0.0:
        return float(np.dot(atoms, w))
    threshold = 1.0 - alpha if alpha > 0.0 else 1.0 + alpha
    order = range(len(atoms) - 1, -1, -1) if alpha > 0.0 else range(len(atoms))
    mass = total = 0.0
    for i in order:
        mass += w[i]
        total += w[i] * atoms[i]
        if mass > threshold:
            return total / mass
    return float(np.dot(atoms, w)) / float(w.sum())


class Risk:
    """An exported risk: ρ on the grids, the weight, and optionally the distributions."""

    def __init__(self, folder):
        with open(os.path.join(folder, "rho.json")) as f:
            self.meta = json.load(f)
        if self.meta.get("format") != 1:
            raise ValueError(f"{folder}/rho.json: format {self.meta.get('format')}, not 1")
        self.alpha = self.meta["alpha"]
        self.layer = self.meta["layer"]
        self.state_names = [a["name"] for a in self.meta["state"]]
        self.error_names = [a["name"] for a in self.meta["error"]]
        self.state_cuts = [np.asarray(a["cuts"], dtype=float) for a in self.meta["state"]]
        self.error_cuts = [np.asarray(a["cuts"], dtype=float) for a in self.meta["error"]]
        files = self.meta["files"]
        self.rho = np.load(os.path.join(folder, files["rho"]))
        self.weight = np.load(os.path.join(folder, files["weight"]))
        self.distributions = self.atoms = self.rho_at_queries = None
        if files.get("distributions"):
            self.distributions = np.load(os.path.join(folder, files["distributions"]))
            self.atoms = np.load(os.path.join(folder, files["atoms"]))
        if files.get("rho_at_queries"):
            self.rho_at_queries = np.load(os.path.join(folder, files["rho_at_queries"]))

    def state_point(self, s):
        """The coordinates of state vertex s."""
        out = []
        for c in self.state_cuts:
            out.append(float(c[s % len(c)]))
            s //= len(c)
        return out

    def rho_at(self, state, error, alpha=None):
        """ρ_α at any state and error (α: the exported one unless given)."""
        if self.distributions is None:
            raise ValueError(
                "this export has no distributions: set `distributions: true` on its "
                "risk.export stage, or bind `queries` to have pipe compute the points"
            )
        alpha = self.alpha if alpha is None else alpha
        si, sw = _interpolants(self.state_cuts, state)
        ei, ew = _interpolants(self.error_cuts, error)
        mix = np.zeros(len(self.atoms))
        for v, a in zip(si, sw):
            for m, b in zip(ei, ew):
                mix += (a * b) * self.distributions[v, m]
        return cvar(self.atoms, mix, alpha)


def load(folder):
    """The risk a `risk.export` stage wrote in `folder`."""
    return Risk(folder)


def _cells(cuts, x):
    """Per point of x (n,): the lower cut index, the weight of the upper cut, and d(weight)/dx
    (0 where x is clamped to the grid)."""
    c = np.asarray(cuts, dtype=float)
    if len(c) == 1:
        zeros = np.zeros(len(x))
        return np.zeros(len(x), dtype=int), zeros, zeros
    xc = np.clip(x, c[0], c[-1])
    lo = np.clip(np.searchsorted(c, xc, side="right") - 1, 0, len(c) - 2)
    width = c[lo + 1] - c[lo]
    w_hi = (xc - c[lo]) / width
    slope = np.where((x > c[0]) & (x < c[-1]), 1.0 / width, 0.0)
    return lo, w_hi, slope


class Surrogate:
    """A differentiable stand-in for ρ(s, ε) at fixed states, for a risk term in a training
    loss: ρ's vertex values interpolated multilinearly over the state grid, then over the
    error grid, with the gradient in ε. (Interpolating ρ is an approximation of ρ at a
    point, which mixes distributions first; it is what a loss needs: cheap and smooth.)"""

    def __init__(self, risk, states):
        states = np.atleast_2d(np.asarray(states, dtype=float))
        n = len(states)
        rows = np.zeros((n, risk.rho.shape[1]))
        stride, corners = 1, [(np.zeros(n, dtype=int), np.ones(n))]
        for d, cuts in enumerate(risk.state_cuts):
            lo, w_hi, _ = _cells(cuts, states[:, d])
            hi = np.minimum(lo + 1, len(cuts) - 1)
            corners = [(i + lo * stride, w * (1 - w_hi)) for i, w in corners] + [
                (i + hi * stride, w * w_hi) for i, w in corners
            ]
            stride *= len(cuts)
        for index, weight in corners:
            rows += weight[:, None] * risk.rho[index]
        self.rows = rows
        self.error_cuts = risk.error_cuts

    def value_and_grad(self, errors, rows=None):
        """ρ at each state's error (n, d_e) and its gradient in the error, (n,), (n, d_e);
        with `rows`, only for those states (a minibatch), errors in the same order."""
        errors = np.atleast_2d(np.asarray(errors, dtype=float))
        table = self.rows if rows is None else self.rows[rows]
        n, de = errors.shape
        cells = [_cells(c, errors[:, d]) for d, c in enumerate(self.error_cuts)]
        value = np.zeros(n)
        grad = np.zeros((n, de))
        for corner in range(2**de):
            index = np.zeros(n, dtype=int)
            weight = np.ones(n)
            partial = [np.ones(n) for _ in range(de)]
            stride = 1
            for d, (lo, w_hi, slope) in enumerate(cells):
                up = (corner >> d) & 1
                cuts = self.error_cuts[d]
                index = index + np.minimum(lo + up, len(cuts) - 1) * stride
                w = w_hi if up else 1 - w_hi
                dw = slope if up else -slope
                for k in range(de):
                    partial[k] = partial[k] * (dw if k == d else w)
                weight = weight * w
                stride *= len(cuts)
            v = table[np.arange(n), index]
            value += weight * v
            for k in range(de):
                grad[:, k] += partial[k] * v
        return value, grad
