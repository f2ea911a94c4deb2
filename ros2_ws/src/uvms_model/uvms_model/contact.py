"""Compliant planar contact (paper eqs. (2), (4)) at the tool tip.

Plane: point p_s_I, inward unit normal n_s_I (into the material). chi = n_s . (p_e_I - p_s_I)
(paper eq. (2)); f = Phi(chi) for chi >= 0 else 0 (paper eq. (4)):
  quadratic: k chi^2 (default, [arimoto2000]) ; hertz: k chi^1.5 ; linear: k chi.
lambda_I (6,) = wrench exerted BY the end-effector ON the environment, about the tool tip, in {I}:
  force f n_s + tangential friction mu f v_t / sqrt(|v_t|^2 + eps^2) (regularised Coulomb; the tool drags
  the surface along its tangential velocity v_t), zero torque (point contact).
"""

from __future__ import annotations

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
    ):
        """k in N/m^p (p = 2, 1.5, 1); friction: Coulomb coefficient mu >= 0; friction_eps: m/s
        regularisation."""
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

    def deformation(self, p_e_I) -> float:
        """chi = n_s . (p_e_I - p_s_I), m (paper eq. (2))."""
        n = self.n_s_I
        return float(
            n[0] * (p_e_I[0] - self.p_s_I[0])
            + n[1] * (p_e_I[1] - self.p_s_I[1])
            + n[2] * (p_e_I[2] - self.p_s_I[2])
        )

    def force(self, chi: float) -> float:
        """f = Phi(chi) N for chi >= 0, else 0 (paper eq. (4))."""
        if chi <= 0.0:
            return 0.0
        if self.p == 2.0:
            return self.k * chi * chi
        if self.p == 1.0:
            return self.k * chi
        return self.k * chi**self.p

    def dforce(self, chi: float) -> float:
        """Phi'(chi) N/m (paper eq. (5)), 0 for chi < 0."""
        if chi <= 0.0:
            return 0.0
        if self.p == 1.0:
            return self.k
        return self.p * self.k * chi ** (self.p - 1.0)

    def inverse_force(self, f: float) -> float:
        """chi such that Phi(chi) = f (f > 0), m."""
        if not (f > 0.0):
            raise ValueError(f"inverse_force needs f > 0, got {f}")
        return (f / self.k) ** (1.0 / self.p)

    def wrench_I(self, p_e_I, v_e_I=None) -> np.ndarray:
        """lambda_I (6,) at the tool tip: [force N; torque N m] exerted on the environment, in {I}."""
        lam = np.zeros(6)
        f = self.force(self.deformation(p_e_I))
        if f == 0.0:
            return lam
        n = self.n_s_I
        lam[:3] = f * n
        if self.friction > 0.0 and v_e_I is not None:
            v = np.asarray(v_e_I, dtype=float)[:3]
            v_t = v - (n @ v) * n
            lam[:3] += self.friction * f * v_t / np.sqrt(v_t @ v_t + self.friction_eps**2)
        return lam

    @staticmethod
    def wrench_in_sensor(lambda_I, p_e_I, R_IS, p_S_I) -> np.ndarray:
        """Contact wrench as seen by the F/T sensor frame {S}: [R_IS^T F_I; R_IS^T (M_I + (p_e - p_S) x F_I)].

        Sign: the same wrench lambda (by the tool on the environment), so pressing along x_S reads +F_x.
        """
        F = np.asarray(lambda_I[:3], dtype=float)
        M = np.asarray(lambda_I[3:], dtype=float)
        r = np.asarray(p_e_I, dtype=float) - np.asarray(p_S_I, dtype=float)
        out = np.empty(6)
        out[:3] = R_IS.T @ F
        out[3:] = R_IS.T @ (M + np.cross(r, F))
        return out
