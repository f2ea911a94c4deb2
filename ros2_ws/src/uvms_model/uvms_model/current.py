"""Sea-current models: callables t (s) -> v_current_I (3,) m/s in {I} (z down) (docs/core-api.md).

Every current also has ``acceleration(t) -> (3,)`` m/s^2, the time derivative of v_current_I in {I}; the
plant feeds it to the added-mass term M_A nu_c_dot (model.py, README "Current"). Plain callables t -> (3,)
are accepted where a current is expected and wrapped by ``as_current`` into a FunctionCurrent (whose
acceleration is a central finite difference).

  ConstantCurrent(v_I)                      acceleration 0
  SinusoidalCurrent(amplitude, omega)       amplitude sin(omega t), exact acceleration
  FunctionCurrent(fn, accel_fn=None)        fn(t); acceleration accel_fn(t) or central difference, h = 1e-4 s
  SeaCurrent(amplitude, omega, phase, bias, gust_std, gust_tau, gust_seed, gust_dt)
                                            bias + amplitude sin(omega t + phase) + Gauss-Markov gusts
  paper_current, no_current                 instances (PaperCurrent, ConstantCurrent(0)), callable as before
"""

from __future__ import annotations

import math
import threading

import numpy as np


def _vec3(x, name) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape == ():
        a = np.full(3, float(a))
    if a.shape != (3,):
        raise ValueError(f"{name}: expected a scalar or shape (3,), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: non-finite value {a}")
    return a.copy()


class ConstantCurrent:
    """Constant current v_I (3,) m/s in {I}."""

    def __init__(self, v_I):
        self.v_I = np.asarray(v_I, dtype=float).reshape(3).copy()

    def __call__(self, t: float) -> np.ndarray:
        return self.v_I.copy()

    def acceleration(self, t: float) -> np.ndarray:
        """d/dt v_I = 0 (m/s^2)."""
        return np.zeros(3)


class SinusoidalCurrent:
    """v_current_I(t) = amplitude sin(omega t), amplitude (3,) m/s per {I} axis, omega rad/s."""

    def __init__(self, amplitude, omega: float):
        self.amplitude = np.asarray(amplitude, dtype=float).reshape(3).copy()
        self.omega = float(omega)

    def __call__(self, t: float) -> np.ndarray:
        return self.amplitude * math.sin(self.omega * t)

    def acceleration(self, t: float) -> np.ndarray:
        """Exact: amplitude omega cos(omega t) (m/s^2)."""
        return self.amplitude * (self.omega * math.cos(self.omega * t))


class PaperCurrent(SinusoidalCurrent):
    """Paper scenario (paper Section IV): 0.1 sin(pi t / 25) m/s along x, y and z of {I}.

    A SinusoidalCurrent(0.1 (1,1,1), pi/25) whose __call__ keeps the historical arithmetic (pi t / 25, not
    (pi / 25) t), so paper_current(t) is bit-identical to the former plain function."""

    def __init__(self):
        super().__init__([0.1, 0.1, 0.1], math.pi / 25.0)

    def __call__(self, t: float) -> np.ndarray:
        s = 0.1 * math.sin(math.pi * t / 25.0)
        return np.array([s, s, s])

    def acceleration(self, t: float) -> np.ndarray:
        c = 0.1 * math.pi / 25.0 * math.cos(math.pi * t / 25.0)
        return np.array([c, c, c])


class FunctionCurrent:
    """Wraps fn(t) -> array-like (3,) m/s in {I}; validates the shape.

    acceleration(t): accel_fn(t) if given, else the central difference (fn(t + h) - fn(t - h)) / (2 h) with
    h = FD_STEP = 1e-4 s (truncation error h^2/6 |v'''|, e.g. 2e-11 m/s^2 for the paper current; fn is
    evaluated at t - h, so it must be defined slightly before the start time)."""

    FD_STEP = 1e-4

    def __init__(self, fn, accel_fn=None):
        if not callable(fn):
            raise TypeError("FunctionCurrent needs a callable t -> (3,)")
        if accel_fn is not None and not callable(accel_fn):
            raise TypeError("FunctionCurrent accel_fn must be a callable t -> (3,) or None")
        self.fn = fn
        self.accel_fn = accel_fn

    @staticmethod
    def _check(v, what):
        v = np.asarray(v, dtype=float)
        if v.shape != (3,):
            raise ValueError(f"current {what} must return shape (3,), got {v.shape}")
        return v

    def __call__(self, t: float) -> np.ndarray:
        return self._check(self.fn(t), "function")

    def acceleration(self, t: float) -> np.ndarray:
        if self.accel_fn is not None:
            return self._check(self.accel_fn(t), "acceleration function")
        h = self.FD_STEP
        return (self(t + h) - self(t - h)) / (2.0 * h)


class SeaCurrent:
    """Composite current in {I} (z down), m/s:

        v_I(t) = bias + amplitude * sin(omega * t + phase) + gust(t)       (element-wise)

    amplitude, phase, bias, gust_std: scalar or (3,); omega: scalar or (3,) rad/s.

    Gusts: per axis a first-order Gauss-Markov process with time constant gust_tau (s) and stationary std
    gust_std (m/s), generated on the grid t_k = k * gust_dt (k = 0, 1, ...) by the exact discretisation
        x_0 = gust_std * z_0,   x_k = a x_{k-1} + gust_std sqrt(1 - a^2) z_k,   a = exp(-gust_dt / gust_tau),
    z_k ~ N(0, I_3) drawn in order from numpy.random.default_rng(gust_seed), in fixed blocks of BLOCK nodes,
    lazily as later times are queried. So the sequence depends on the seed only, never on the order or
    the times of the queries. Between grid points: C1 cubic Hermite with Catmull-Rom tangents
    m_k = (x_{k+1} - x_{k-1}) / (2 gust_dt) (m_0 = 0); gust(t) = x_0 for t <= 0. acceleration() is the exact
    derivative of that piecewise cubic (continuous, piecewise quadratic). At the grid points the gust has
    exactly the stationary std and correlation exp(-|dt|/gust_tau); between them the interpolant is a
    smoothed version: its std is lowest at the interval midpoints, by about 12 % x gust_dt / gust_tau
    (0.6 % with the defaults gust_dt = 0.05 s, gust_tau = 1 s).
    gust_std = 0 on every axis: no gusts and no RNG use. Memory: the grid is kept, ~120 bytes per grid point
    up to the latest time queried (8.6 MB per simulated hour at gust_dt = 0.05 s).
    """

    BLOCK = 1024  # grid nodes generated per extension (fixed: part of the definition of the sequence)
    _KEYS = ("amplitude", "omega", "phase", "bias", "gust_std", "gust_tau", "gust_seed", "gust_dt")

    def __init__(
        self,
        amplitude=(0.0, 0.0, 0.0),
        omega=0.0,
        phase=(0.0, 0.0, 0.0),
        bias=(0.0, 0.0, 0.0),
        gust_std=(0.0, 0.0, 0.0),
        gust_tau: float = 1.0,
        gust_seed: int = 0,
        gust_dt: float = 0.05,
    ):
        self.amplitude = _vec3(amplitude, "amplitude")
        self.omega = _vec3(omega, "omega")
        self.phase = _vec3(phase, "phase")
        self.bias = _vec3(bias, "bias")
        self.gust_std = _vec3(gust_std, "gust_std")
        if np.any(self.gust_std < 0.0):
            raise ValueError(f"gust_std must be >= 0, got {self.gust_std}")
        self.gust_tau = float(gust_tau)
        if not (math.isfinite(self.gust_tau) and self.gust_tau > 0.0):
            raise ValueError(f"gust_tau must be a positive finite number (s), got {gust_tau}")
        self.gust_dt = float(gust_dt)
        if not (math.isfinite(self.gust_dt) and self.gust_dt > 0.0):
            raise ValueError(f"gust_dt must be a positive finite number (s), got {gust_dt}")
        if isinstance(gust_seed, bool) or int(gust_seed) != gust_seed:
            raise ValueError(f"gust_seed must be an integer, got {gust_seed!r}")
        self.gust_seed = int(gust_seed)
        self._wave = bool(np.any(self.amplitude != 0.0))
        self._gusts = bool(np.any(self.gust_std > 0.0))
        # per-axis float coefficients of the wave (hot path: 3-vector numpy calls cost more than the maths)
        self._wave_v = tuple(zip(*(a.tolist() for a in (self.bias, self.amplitude, self.omega, self.phase))))
        self._wave_a = tuple(
            zip((self.amplitude * self.omega).tolist(), self.omega.tolist(), self.phase.tolist())
        )
        self._a = math.exp(-self.gust_dt / self.gust_tau)
        self._inv_dt = 1.0 / self.gust_dt
        self._rng = np.random.default_rng(self.gust_seed) if self._gusts else None
        self._nodes: list[np.ndarray] = []  # node blocks (BLOCK, 3): x_k, k = b*BLOCK + i
        self._coef: list[np.ndarray] = []  # interval blocks (BLOCK, 4, 3): cubic in s of interval k
        self._lock = threading.Lock()  # extension only (two threads never generate the same block twice)

    def __getstate__(self):  # picklable / deep-copyable (the lock is recreated)
        state = self.__dict__.copy()
        del state["_lock"]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._lock = threading.Lock()

    @classmethod
    def from_dict(cls, spec) -> SeaCurrent:
        """From a mapping with (a subset of) the constructor's keys, e.g. a scenario file's section."""
        unknown = sorted(set(spec) - set(cls._KEYS))
        if unknown:
            raise ValueError(f"SeaCurrent: unknown key(s) {unknown}; allowed: {list(cls._KEYS)}")
        return cls(**dict(spec))

    # ---------------------------------------------------------------- gust grid
    def _new_node_block(self):
        """Next BLOCK grid nodes of the Gauss-Markov recursion (BLOCK x 3 normal draws, in order)."""
        z = self._rng.standard_normal((self.BLOCK, 3)).tolist()
        a = self._a
        s0 = self.gust_std.tolist()
        s1 = [s * math.sqrt(1.0 - a * a) for s in s0]
        out = []
        if not self._nodes:
            x = [s0[j] * z[0][j] for j in range(3)]
            out.append(x)
            z = z[1:]
        else:
            x = self._nodes[-1][-1].tolist()
        for zk in z:
            x = [a * x[0] + s1[0] * zk[0], a * x[1] + s1[1] * zk[1], a * x[2] + s1[2] * zk[2]]
            out.append(x)
        self._nodes.append(np.array(out))

    def _new_coef_block(self):
        """Hermite coefficients of the next BLOCK intervals (needs the nodes up to 2 past the block)."""
        b = len(self._coef)
        B = self.BLOCK
        while len(self._nodes) < b + 2:
            self._new_node_block()
        cur, nxt = self._nodes[b], self._nodes[b + 1]
        prev = self._nodes[b - 1][-1:] if b > 0 else cur[:1]
        X = np.concatenate([prev, cur, nxt[:2]])  # nodes k-1 .. k+B+1 for k = b*B
        D = 0.5 * (X[2:] - X[:-2])  # gust_dt * tangent at nodes b*B .. b*B + B
        if b == 0:
            D[0] = 0.0  # m_0 = 0: C1 join with the constant x_0 for t <= 0
        x0, x1 = X[1 : B + 1], X[2 : B + 2]
        d0, d1 = D[:B], D[1 : B + 1]
        C = np.empty((B, 4, 3))
        C[:, 0] = x0
        C[:, 1] = d0
        C[:, 2] = 3.0 * (x1 - x0) - 2.0 * d0 - d1
        C[:, 3] = 2.0 * (x0 - x1) + d0 + d1
        self._coef.append(C)

    def _interval(self, t):
        """(coefficients (4, 3), s in [0, 1)) of the grid interval containing t > 0."""
        u = t * self._inv_dt
        k = int(u)
        s = u - k
        b, i = divmod(k, self.BLOCK)
        if len(self._coef) <= b:
            with self._lock:
                while len(self._coef) <= b:
                    self._new_coef_block()
        return self._coef[b][i], s

    def gust(self, t: float) -> np.ndarray:
        """Gust velocity (3,) m/s at t (x_0 for t <= 0; zeros without gusts)."""
        if not self._gusts:
            return np.zeros(3)
        if t <= 0.0:
            self._interval(0.0)
            return self._nodes[0][0].copy()
        C, s = self._interval(t)
        return np.array([1.0, s, s * s, s * s * s]) @ C

    def gust_rate(self, t: float) -> np.ndarray:
        """d/dt gust(t) (3,) m/s^2, exact for the piecewise cubic (0 for t <= 0)."""
        if not self._gusts or t <= 0.0:
            return np.zeros(3)
        C, s = self._interval(t)
        w = self._inv_dt
        return np.array([0.0, w, 2.0 * w * s, 3.0 * w * s * s]) @ C

    # ---------------------------------------------------------------- current
    def __call__(self, t: float) -> np.ndarray:
        if self._wave:  # bias + amplitude sin(omega t + phase), per axis
            v = np.array([b + a * math.sin(w * t + p) for b, a, w, p in self._wave_v])
        else:
            v = self.bias.copy()
        if self._gusts:
            v += self.gust(t)
        return v

    def acceleration(self, t: float) -> np.ndarray:
        """d/dt v_I(t) (3,) m/s^2: amplitude omega cos(omega t + phase) + gust_rate(t) (exact)."""
        if self._wave:
            a = np.array([aw * math.cos(w * t + p) for aw, w, p in self._wave_a])
        else:
            a = np.zeros(3)
        if self._gusts:
            a += self.gust_rate(t)
        return a


def as_current(current):
    """A current object with acceleration(): None -> no_current; objects that already have an
    acceleration method unchanged; any other callable t -> (3,) wrapped in FunctionCurrent."""
    if current is None:
        return no_current
    if callable(getattr(current, "acceleration", None)):
        return current
    return FunctionCurrent(current)


paper_current = PaperCurrent()
no_current = ConstantCurrent([0.0, 0.0, 0.0])
