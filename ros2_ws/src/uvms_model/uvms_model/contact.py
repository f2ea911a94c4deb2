"""Compliant planar contact (paper eqs. (2), (4)) at the tool tip.

Plane: point p_s_I, inward unit normal n_s_I (into the material). chi = n_s . (p_e_I - p_s_I)
(paper eq. (2)); f = Phi(chi) for chi >= 0 else 0 (paper eq. (4)):
  quadratic: k chi^2 (default, [arimoto2000]) ; hertz: k chi^1.5 ; linear: k chi.
lambda_I (6,) = wrench exerted BY the end-effector ON the environment, about the tool tip, in {I}:
  force f n_s + tangential friction mu f v_t / sqrt(|v_t|^2 + eps^2) (regularised Coulomb; the tool drags
  the surface along its tangential velocity v_t), zero torque (point contact).
Stiffness that changes during the run (a softer or harder patch of the wall): k_schedule = ((t_1, k_1), ...),
t strictly increasing, k > 0: stiffness(t) = k for t < t_1 and k_i for t_i <= t < t_{i+1} (piecewise
constant). force / dforce / inverse_force / wrench_I take an optional time t; t=None means the base k.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

_EXP = {"quadratic": 2.0, "hertz": 1.5, "linear": 1.0}


class ContactModel:
    def __init__(
        self,
        p_s_I,
        n_s_I,
        law: str = "quadratic",
        k: float = 300.0,
        friction: float = 0.0,
        friction_eps: float = 1e-3,
        k_schedule=None,
    ):
        """k in N/m^p (p = 2, 1.5, 1); friction: Coulomb coefficient mu >= 0; friction_eps: m/s
        regularisation; k_schedule: None or a sequence of (t s, k N/m^p) pairs (module docstring)."""
        if law not in _EXP:
            raise ValueError(f"contact law must be one of {sorted(_EXP)}, got {law!r}")
        n = np.asarray(n_s_I, dtype=float).reshape(3)
        nn = np.linalg.norm(n)
        if not np.isfinite(nn) or abs(nn - 1.0) > 1e-6:
            raise ValueError(f"n_s_I must be a unit vector, |n| = {nn}")
        if not (k > 0.0):
            raise ValueError(f"contact stiffness k must be > 0, got {k}")
        if friction < 0.0 or friction_eps <= 0.0:
            raise ValueError("friction must be >= 0 and friction_eps > 0")
        self.p_s_I = np.asarray(p_s_I, dtype=float).reshape(3).copy()
        self.n_s_I = n / nn
        self.law = law
        self.k = float(k)
        self.p = _EXP[law]
        self.friction = float(friction)
        self.friction_eps = float(friction_eps)
        self.k_schedule = _check_schedule(k_schedule)
        self._sched_t = [t for t, _ in self.k_schedule] if self.k_schedule else None
        self._sched_k = [k for _, k in self.k_schedule] if self.k_schedule else None
        self._n3 = tuple(self.n_s_I.tolist())  # plain floats for the per-step scalar maths
        self._p3 = tuple(self.p_s_I.tolist())

    @property
    def uses_velocity(self) -> bool:
        """True if wrench_I depends on the tool velocity v_e_I (friction > 0); else v_e_I may be None."""
        return self.friction > 0.0

    def stiffness(self, t=None) -> float:
        """k at time t (s): the base k before the first scheduled time (and for t=None), k_i from t_i on."""
        if t is None or self._sched_t is None:
            return self.k
        i = bisect_right(self._sched_t, t)
        return self.k if i == 0 else self._sched_k[i - 1]

    def deformation(self, p_e_I) -> float:
        """chi = n_s . (p_e_I - p_s_I), m (paper eq. (2))."""
        n0, n1, n2 = self._n3
        s0, s1, s2 = self._p3
        p0, p1, p2 = p_e_I.tolist() if isinstance(p_e_I, np.ndarray) else p_e_I
        return float(n0 * (p0 - s0) + n1 * (p1 - s1) + n2 * (p2 - s2))

    def force(self, chi: float, t=None) -> float:
        """f = Phi(chi) N for chi >= 0, else 0 (paper eq. (4)), with the stiffness at time t."""
        if chi <= 0.0:
            return 0.0
        k = self.k if t is None or self._sched_t is None else self.stiffness(t)
        if self.p == 2.0:
            return k * chi * chi
        if self.p == 1.0:
            return k * chi
        return k * chi**self.p

    def dforce(self, chi: float, t=None) -> float:
        """Phi'(chi) N/m (paper eq. (5)), 0 for chi < 0, with the stiffness at time t."""
        if chi <= 0.0:
            return 0.0
        k = self.k if t is None or self._sched_t is None else self.stiffness(t)
        if self.p == 1.0:
            return k
        return self.p * k * chi ** (self.p - 1.0)

    def inverse_force(self, f: float, t=None) -> float:
        """chi such that Phi(chi) = f (f > 0), m, with the stiffness at time t."""
        if not (f > 0.0):
            raise ValueError(f"inverse_force needs f > 0, got {f}")
        return (f / self.stiffness(t)) ** (1.0 / self.p)

    def wrench_I(self, p_e_I, v_e_I=None, t=None) -> np.ndarray:
        """lambda_I (6,) at the tool tip: [force N; torque N m] exerted on the environment, in {I}; the
        stiffness is that at time t (s; None: the base k)."""
        return self.wrench_and_force(p_e_I, v_e_I, t)[0]

    def wrench_and_force(self, p_e_I, v_e_I=None, t=None):
        """(lambda_I (6,) as wrench_I, f = Phi(chi) N, its normal component n_s . lambda_I[:3])."""
        f = self.force(self.deformation(p_e_I), t)
        if f == 0.0:
            return np.zeros(6), f
        n0, n1, n2 = self._n3
        lam = np.array([f * n0, f * n1, f * n2, 0.0, 0.0, 0.0])
        if self.friction > 0.0 and v_e_I is not None:
            n = self.n_s_I
            v = np.asarray(v_e_I, dtype=float)[:3]
            v_t = v - (n @ v) * n
            lam[:3] += self.friction * f * v_t / np.sqrt(v_t @ v_t + self.friction_eps**2)
        return lam, f

    @staticmethod
    def wrench_in_sensor(lambda_I, p_e_I, R_IS, p_S_I) -> np.ndarray:
        """Contact wrench as seen by the F/T sensor frame {S}: [R_IS^T F_I; R_IS^T (M_I + (p_e - p_S) x F_I)].

        Sign: the same wrench lambda (by the tool on the environment), so pressing along x_S reads +F_x.
        """
        F = np.asarray(lambda_I[:3], dtype=float)
        M = np.asarray(lambda_I[3:], dtype=float)
        r0, r1, r2 = (np.asarray(p_e_I, dtype=float) - np.asarray(p_S_I, dtype=float)).tolist()
        F0, F1, F2 = F.tolist()
        M0, M1, M2 = M.tolist()
        # M + r x F written out (np.cross costs ~10 us per call in its generic axis handling)
        Mt = np.array([M0 + (r1 * F2 - r2 * F1), M1 + (r2 * F0 - r0 * F2), M2 + (r0 * F1 - r1 * F0)])
        out = np.empty(6)
        out[:3] = R_IS.T @ F
        out[3:] = R_IS.T @ Mt
        return out


def _check_schedule(k_schedule) -> tuple:
    """Validated k_schedule as a tuple of (t, k) float pairs (empty for None)."""
    if k_schedule is None:
        return ()
    try:
        pairs = [tuple(e) for e in k_schedule]
    except TypeError:
        raise ValueError(f"k_schedule must be a sequence of (t, k) pairs, got {k_schedule!r}") from None
    out = []
    for i, e in enumerate(pairs):
        if len(e) != 2:
            raise ValueError(f"k_schedule[{i}] must be a (t, k) pair, got {e!r}")
        t, k = float(e[0]), float(e[1])
        if not math.isfinite(t):
            raise ValueError(f"k_schedule[{i}]: time t must be finite, got {t}")
        if not (math.isfinite(k) and k > 0.0):
            raise ValueError(f"k_schedule[{i}]: stiffness k must be > 0 and finite, got k = {k} at t = {t}")
        if out and not (t > out[-1][0]):
            raise ValueError(
                f"k_schedule times must be strictly increasing: t[{i}] = {t} after t[{i - 1}] = {out[-1][0]}"
            )
        out.append((t, k))
    return tuple(out)
