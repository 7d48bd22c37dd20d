"""The estimator: image → (p̂, θ̂) by one hidden layer of tanh units, trained by Adam on a
loss whose gradient the caller gives (mean squared error, plus a risk term)."""

import numpy as np

SCALE = np.array([10.0, 30.0])  # outputs are in these units of p (m) and θ (deg)


class Estimator:
    def __init__(self, inputs, hidden, rng):
        self.w1 = rng.standard_normal((inputs, hidden)) / np.sqrt(inputs)
        self.b1 = np.zeros(hidden)
        self.w2 = rng.standard_normal((hidden, 2)) / np.sqrt(hidden)
        self.b2 = np.zeros(2)
        self.mean = np.zeros(inputs)
        self.scale = np.ones(inputs)

    def _forward(self, x):
        xs = (x - self.mean) / self.scale
        z = np.tanh(xs @ self.w1 + self.b1)
        return SCALE * (z @ self.w2 + self.b2), z, xs

    def __call__(self, x):
        """Estimates (n, 2) of images (n, d)."""
        return self._forward(x)[0]

    def fit(self, x, grad, epochs, batch, lr, rng):
        """Adam on mean(loss); grad(rows, estimates) is d loss / d estimate, (len(rows), 2)."""
        self.mean = x.mean(axis=0)
        self.scale = x.std(axis=0) + 1e-6
        params = [self.w1, self.b1, self.w2, self.b2]
        m = [np.zeros_like(q) for q in params]
        v = [np.zeros_like(q) for q in params]
        t = 0
        for _ in range(epochs):
            order = rng.permutation(len(x))
            for k in range(0, len(x), batch):
                rows = order[k : k + batch]
                out, z, xs = self._forward(x[rows])
                g_out = SCALE * grad(rows, out) / len(rows)
                g_z = (g_out @ self.w2.T) * (1.0 - z**2)
                grads = [xs.T @ g_z, g_z.sum(axis=0), z.T @ g_out, g_out.sum(axis=0)]
                t += 1
                for q, g, mq, vq in zip(params, grads, m, v):
                    mq *= 0.9
                    mq += 0.1 * g
                    vq *= 0.999
                    vq += 0.001 * g * g
                    q -= lr * (mq / (1 - 0.9**t)) / (np.sqrt(vq / (1 - 0.999**t)) + 1e-8)

    def save(self, path):
        np.savez(path, w1=self.w1, b1=self.b1, w2=self.w2, b2=self.b2, mean=self.mean, scale=self.scale)

    @staticmethod
    def load(path):
        f = np.load(path)
        e = Estimator.__new__(Estimator)
        e.w1, e.b1, e.w2, e.b2, e.mean, e.scale = (f[k] for k in ("w1", "b1", "w2", "b2", "mean", "scale"))
        return e
