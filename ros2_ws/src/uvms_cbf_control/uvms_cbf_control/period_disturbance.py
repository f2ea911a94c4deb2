"""The lumped disturbance of the last control period, measured one period late, and the bound of the next
period's (derivation note D30), pure numpy.

Over a period [t_{k-1}, t_k] with tau held (zero-order hold), define the period's disturbance delta_k by
the nominal one-step prediction (paper eq. (7) integrated with the rectangle rule at t_{k-1}):
    M_{k-1} (zeta_k - zeta_{k-1}) = dt (tau_{k-1} - (h + J^T lambda)_{k-1} - delta_k).
It lumps everything the nominal model and the rectangle rule do not capture (current drag, model error,
the contact force's estimation error, the variation of h within the period) and is known exactly at t_k,
from zeta_k. The next period's delta_{k+1} is what the rows at t_k must bound: its best prediction is
delta_k (the momentum observer of derivation note D26 with the gain 1 / dt, its observed error added
back), and its error delta_{k+1} - delta_k is one period's change of the disturbance, bounded by the
design's rate (DisturbanceDesign.increment, per DOF) plus the change of the contact force's estimation
error along J^T n_s (the force filter's change bound, derivation note D29) and the inertia's model error
on one period's change of acceleration. At the first cycle nothing has been measured: the prediction is
0 and the error is the disturbance itself, bounded by the design's initial set (the drag of the design
current at rest at its corners, the model error on it, the restoring error).

Every cycle checks the last cycle's claim: the measured delta_k against the prediction and the bound the
rows used (`DisturbanceTracker.update` returns whether it held).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CHECK_ATOL = 1e-8  # N, N m: rounding of the measured disturbance (its terms are of order 1-100)


@dataclass(frozen=True)
class DisturbanceDesign:
    """What the rows may assume of the disturbance (the design envelope: uvms_scenario.design_envelope)."""

    increment: np.ndarray  # (n,) per-DOF bound of one period's change of delta (box, N / N m)
    initial_vectors: np.ndarray  # (m, n) the initial set's vertices: delta at rest at the design's corners
    initial_box: np.ndarray  # (n,) per-DOF box added to every vertex (e.g. the restoring error)
    # (n,) model error x one period's acceleration change: M_true = (1 + e) M with |e| <= model error turns
    # an acceleration change dzeta_dot into the disturbance change e M dzeta_dot
    inertia_step: np.ndarray
    # (n,) the inertia part's bound over any shift: model error x the largest change of acceleration the
    # design admits (twice its acceleration bound); None: no bound beyond n x inertia_step
    inertia_cap: np.ndarray | None = None
    # (n,) the acceleration bound the design assumes (the drag term's and the inertia cap's), checked on
    # every measured period's mean acceleration (DisturbanceTracker.accel_within); None: not checked
    acceleration_max: np.ndarray | None = None


@dataclass(frozen=True)
class DisturbanceClaim:
    """What the rows of one cycle assume of the next period's delta: prediction + error set, the error set
    being conv(vertices) + a per-DOF box + s force_direction (|s| <= force_scale) + M a (|a_i| <=
    inertia_step_i: the inertia's model error on the change of acceleration)."""

    prediction: np.ndarray  # (n,) known part
    vertices: np.ndarray  # (m, n): the initial set's vertices at the first cycle, else one zero vertex
    box: np.ndarray  # (n,)
    force_direction: np.ndarray  # (n,) J^T n_s
    force_scale: float  # N: bound of the force estimate's error (its change, after the first cycle)
    inertia_step: np.ndarray  # (n,) acceleration units
    first: bool  # nothing measured yet: the error set is the design's initial set
    inertia_cap: np.ndarray | None = None  # (n,) the inertia part over any shift (DisturbanceDesign)

    def over(self, n: float) -> DisturbanceClaim:
        """The claim for an interval n periods of shift after the measured one (the free-running graph's
        lead and hold, derivation note D32; the tracker's unmeasured periods): n x the change parts, the
        inertia part at most inertia_cap (an acceleration bounded by A changes by at most 2 A over any
        shift); the first cycle's claim is the whole initial set already and is returned unchanged, as is
        n = 1."""
        if n == 1 or self.first:
            return self
        inertia = n * self.inertia_step
        if self.inertia_cap is not None:
            inertia = np.minimum(inertia, self.inertia_cap)
        return DisturbanceClaim(
            self.prediction,
            self.vertices,
            n * self.box,
            self.force_direction,
            n * self.force_scale,
            inertia,
            False,
            self.inertia_cap,
        )

    def hull(self, M) -> np.ndarray:
        """Per-DOF bound of |error| (the box hull of the error set)."""
        return (
            np.abs(self.vertices).max(axis=0)
            + self.box
            + np.abs(self.force_direction) * self.force_scale
            + np.abs(M) @ self.inertia_step
        )

    def accel_bound(self, M_inv) -> np.ndarray:
        """Per-DOF bound of |(M^-1 error)_i| over the error set (the velocity rows' margin x rho / dt)."""
        return (
            np.abs(self.vertices @ M_inv.T).max(axis=0)
            + np.abs(M_inv) @ self.box
            + np.abs(M_inv @ self.force_direction) * self.force_scale
            + self.inertia_step
        )

    def power_bound(self, v, M) -> float:
        """Bound of |v^T error| over the error set (the energy row's robust term for direction v)."""
        v = np.asarray(v, float)
        return float(
            np.abs(self.vertices @ v).max()
            + np.abs(v) @ self.box
            + abs(float(v @ self.force_direction)) * self.force_scale
            + np.abs(M @ v) @ self.inertia_step
        )


class DisturbanceTracker:
    """update(t, M, zeta, tau_applied, hJ, J_t_n, force_error, force_change, input_half) -> (claim for the
    next period, held) once per cycle.

    tau_applied: the mean command that acted since the previous update (None: unknown, the free-running
    graph without a report of it: nothing is measured, the last measurement ages one more period and the
    cycle's claim is not checked, held False); input_half: its per-DOF half-width (D32; 0 when it is the
    held command), which bounds the measurement's error: it widens the check and the next claim's box.
    hJ: h + J^T lambda (nominal model, the contact force the controller uses) now; J_t_n: J^T n_s (10,)
    now; force_error: the bound of that force's error now, force_change: of its change to the next cycle
    (D29). held: whether the last cycle's claim contained the delta measured now (None at the first
    cycle). accel_within: whether the last measured period's mean acceleration was inside the design's
    acceleration_max (None: nothing measured or no bound), the assumption of the inertia cap (D32)."""

    def __init__(self, design: DisturbanceDesign, measured: bool = True):
        self.design = design
        # False (an ablation): no known part, the design's whole initial set in every cycle
        self.measured = measured
        self.reset()

    def reset(self):
        self.prev = None  # (t, M, zeta, hJ) of the last cycle
        self.claim = None
        self.delta = None  # the last measured delta (n,)
        self.age = 1  # periods since the measured one (> 1 while tau_applied is unknown)
        self.half = None  # (n,) the last measurement's error bound from the command's half-width
        self.accel_within = None

    def update(self, t, M, zeta, tau_applied, hJ, J_t_n, force_error, force_change, input_half=None):
        n = len(zeta)
        held = None
        if self.prev is not None and t > self.prev[0]:
            t0, M0, z0, hJ0 = self.prev
            if tau_applied is None:  # what acted is unknown: nothing measured, not checked
                held, self.age = False, self.age + 1
            else:
                self.delta = tau_applied - hJ0 - M0 @ (zeta - z0) / (t - t0)
                err = self.delta - self.claim.prediction
                bound = self.claim.hull(M0) + (0.0 if input_half is None else input_half)
                held = bool(np.all(np.abs(err) <= bound * (1.0 + 1e-9) + CHECK_ATOL))
                a_max = self.design.acceleration_max
                if a_max is not None:
                    accel = np.abs(zeta - z0) / (t - t0)
                    self.accel_within = bool(np.all(accel <= a_max * (1.0 + 1e-9)))
                self.age, self.half = 1, input_half
        self.prev = (t, M, np.array(zeta, float), np.array(hJ, float))
        d = self.design
        J_t_n = np.array(J_t_n, float)
        if self.delta is None or not self.measured:  # nothing measured (yet): the error is delta itself
            self.claim = DisturbanceClaim(
                np.zeros(n),
                d.initial_vectors,
                d.initial_box,
                J_t_n,
                float(force_error),
                d.inertia_step,
                self.delta is None,
                d.inertia_cap,
            )
        else:  # one period's change: the design's rate, and the change of the contact force's error
            self.claim = DisturbanceClaim(
                self.delta.copy(),
                np.zeros((1, n)),
                d.increment if self.half is None else d.increment + self.half,
                J_t_n,
                float(force_change),
                d.inertia_step,
                False,
                d.inertia_cap,
            ).over(self.age)
        return self.claim, held
