"""Desired force, in-plane path and orientation of a scenario as functions of time (pure numpy).

The paper leaves the in-plane trajectory unspecified (Section IV shows one run); this is the project's
documented choice. In tangent coordinates of the contact plane,
  p_d(t) = p_t0 + s(t) * shape(t), with
    figure8: shape = [A1 sin(w t), A2 sin(2 w t)]  (lemniscate of Gerono)
    circle : shape = [A1 sin(w t), A2 (1 - cos(w t))]
    hold   : shape = 0
  w = 2 pi / period, s(t) a C1 smoothstep ramp 0 -> 1 over `ramp` seconds so that p_d_dot(0) = 0.
f_d(t) and its exact derivative from the scenario's force profile (uvms_scenario.force_profile; the
paper's Section IV uses a constant), R_d constant, omega_d = 0. p_t0 is the in-plane start point, known
only once the initial state is solved (uvms_scenario.assembly).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .force_profile import ForceProfile
from .scenario import Scenario, TrajectoryShape

_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


class ReferenceSample(NamedTuple):
    f_d: float  # desired normal force, N
    f_d_dot: float  # N/s
    p_d_t: np.ndarray  # (2,) desired in-plane position along (t1_I, t2_I), m
    p_d_dot_t: np.ndarray  # (2,) m/s
    R_d_IE: np.ndarray  # (3, 3) desired end-effector orientation
    omega_d_I: np.ndarray  # (3,) desired angular velocity in {I}, rad/s


@dataclass(frozen=True)
class Reference:
    """The references of one scenario run. at(t) -> ReferenceSample."""

    shape: TrajectoryShape
    amplitude: np.ndarray  # (2,) m
    period: float  # s
    ramp: float  # s
    force: ForceProfile  # f_d(t), N
    R_d_IE: np.ndarray  # (3, 3)
    p_t0: np.ndarray  # (2,) in-plane start point, m
    # [(t, at(t))] of the last call (one tuple, swapped whole): the layers and the recorder ask for the
    # same t within one control period
    _last: list = field(default_factory=lambda: [(None, None)], init=False, repr=False, compare=False)

    @classmethod
    def of(cls, scenario: Scenario, p_t0) -> Reference:
        tr = scenario.trajectory
        p = np.array(p_t0, dtype=float)
        p.setflags(write=False)
        return cls(tr.type, tr.amplitude, float(tr.period), float(tr.ramp), scenario.force.f_d, tr.R_d_IE, p)

    def at(self, t) -> ReferenceSample:
        t_last, sample = self._last[0]
        if t != t_last:
            sample = self._at(t)
            self._last[0] = (t, sample)
        return sample

    def _at(self, t) -> ReferenceSample:
        # 2-vectors in plain floats (hot path: numpy calls on 2-vectors cost more than the maths)
        A0, A1 = self.amplitude.tolist()
        w = 2.0 * math.pi / self.period
        T = self.ramp
        if T > 0 and t < T:
            x = t / T
            s, sd = 3 * x * x - 2 * x**3, (6 * x - 6 * x * x) / T
        else:
            s, sd = 1.0, 0.0
        if self.shape is TrajectoryShape.FIGURE8:
            sh = (A0 * math.sin(w * t), A1 * math.sin(2 * w * t))
            shd = (A0 * w * math.cos(w * t), A1 * 2 * w * math.cos(2 * w * t))
        elif self.shape is TrajectoryShape.CIRCLE:
            sh = (A0 * math.sin(w * t), A1 * (1.0 - math.cos(w * t)))
            shd = (A0 * w * math.cos(w * t), A1 * w * math.sin(w * t))
        else:
            sh, shd = (0.0, 0.0), (0.0, 0.0)
        p0, p1 = self.p_t0.tolist()
        p = np.array([p0 + s * sh[0], p1 + s * sh[1]])
        pd = np.array([sd * sh[0] + s * shd[0], sd * sh[1] + s * shd[1]])
        p.setflags(write=False)  # shared by the callers of at(t) with the same t
        pd.setflags(write=False)
        f_d, f_d_dot = self.force.at(t)
        return ReferenceSample(f_d, f_d_dot, p, pd, self.R_d_IE, _ZERO3)


def desired_force(scenario: Scenario, t) -> np.ndarray:
    """f_d(t) of a scenario at the times t (s, array-like) -> array of N, for the analysis (judging the
    true force against the desired one at the analysed samples)."""
    return scenario.force.f_d.values(np.asarray(t, dtype=float))[0]
