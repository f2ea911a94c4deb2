"""Geometry of the task scene drawn as markers, pure numpy, every point in {I} (world_ned).

- the wall: a thin box on the contact plane, on the material side of its surface (n_s_I points into it);
- the desired in-plane path p_s_I + T_I p_d(t) over the run, and the desired point at time t;
- the position-bound box: the in-plane rectangle the tool must stay in at time t, e_p in [-Mlo, Mhi] of
  (e_y, e_z) around p_d(t) (paper eq. (11)), on the wall's surface;
- the contact-force arrows from the tool tip: the measured force (F/T sensor, rotated into {I}) and the
  true one (ground truth lambda_I), both the force the tool exerts on the wall, scaled m per N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_scenario.reference import Reference
from uvms_scenario.task import Plane


@dataclass(frozen=True)
class SceneConfig:
    force_scale: float  # arrow length per newton, m/N
    wall_size: float  # side of the drawn wall square, m
    wall_thickness: float  # m
    path_step: float  # sampling step of the desired path, s


@dataclass(frozen=True)
class Box:
    centre_I: np.ndarray  # (3,)
    R_IX: np.ndarray  # (3, 3) box axes in {I}
    size: np.ndarray  # (3,) edge lengths along the box axes, m


@dataclass(frozen=True)
class TaskScene:
    """What does not change during a run: the plane, the reference, the bounds, the sampled path."""

    plane: Plane
    reference: Reference
    M_lo_p: np.ndarray  # (2,) lower bounds of (e_y, e_z), m
    M_hi_p: np.ndarray  # (2,) upper bounds, m
    config: SceneConfig
    wall: Box
    path_I: np.ndarray  # (N, 3)

    @classmethod
    def of(cls, plane: Plane, reference: Reference, M_lo, M_hi, duration: float, config: SceneConfig):
        """M_lo, M_hi: the scenario's bounds on [f, y, z, o1, o2, o3]; duration: s of path to draw."""
        times = np.arange(0.0, duration + 0.5 * config.path_step, config.path_step)
        return cls(
            plane,
            reference,
            np.asarray(M_lo, float)[1:3].copy(),
            np.asarray(M_hi, float)[1:3].copy(),
            config,
            wall_box(plane, config.wall_size, config.wall_thickness),
            path_points(plane, reference, times),
        )


def wall_box(plane: Plane, size: float, thickness: float) -> Box:
    """The wall as a box: its face on the plane, centred on p_s_I, extending into the material."""
    n, t1 = plane.n_s_I, plane.t1_I
    R_IX = np.column_stack([t1, np.cross(n, t1), n])  # right-handed, z along the inward normal
    return Box(plane.p_s_I + 0.5 * thickness * n, R_IX, np.array([size, size, thickness]))


def in_plane_point(plane: Plane, p_t) -> np.ndarray:
    """The point of the plane at tangent coordinates p_t (2,): p_s_I + T_I p_t."""
    return plane.p_s_I + plane.T_I @ np.asarray(p_t, float)


def path_points(plane: Plane, reference: Reference, times) -> np.ndarray:
    """(N, 3) points of the desired in-plane path at the given times."""
    return np.array([in_plane_point(plane, reference.at(float(t)).p_d_t) for t in times])


def bound_rectangle(plane: Plane, p_d_t, M_lo_p, M_hi_p) -> np.ndarray:
    """(5, 3) closed rectangle of the tool positions with e_p = T^T (x - p_s) - p_d in [-Mlo, Mhi]."""
    lo, hi = -np.asarray(M_lo_p, float), np.asarray(M_hi_p, float)
    corners = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1]), (lo[0], lo[1])]
    p_d_t = np.asarray(p_d_t, float)
    return np.array([in_plane_point(plane, p_d_t + np.array(c)) for c in corners])


def force_arrow(origin_I, force_I, scale: float) -> np.ndarray:
    """(2, 3) start and end of an arrow for force_I (N) drawn from origin_I, scale m/N."""
    origin_I = np.asarray(origin_I, float)
    return np.array([origin_I, origin_I + scale * np.asarray(force_I, float)])


@dataclass(frozen=True)
class SceneState:
    """The moving part of the scene at one time, every point in {I}."""

    desired_I: np.ndarray  # (3,) desired tool position on the wall
    bounds_I: np.ndarray  # (5, 3) the position-bound rectangle
    force_measured_I: np.ndarray | None  # (2, 3) arrow, None before the first sample
    force_true_I: np.ndarray | None  # (2, 3) arrow, None before the first sample


def scene_state(task: TaskScene, t: float, p_e_I, R_IS, wrench_S, p_contact_I, lambda_I) -> SceneState:
    """The scene at time t: p_e_I, R_IS the tool tip and sensor attitude (from the transforms), wrench_S
    the measured F/T wrench (6,) in {S} or None, p_contact_I and lambda_I (6,) the true tool position
    and contact wrench or None."""
    p_d_t = task.reference.at(float(t)).p_d_t
    scale = task.config.force_scale
    measured = None
    if wrench_S is not None:
        measured = force_arrow(p_e_I, np.asarray(R_IS, float) @ np.asarray(wrench_S, float)[:3], scale)
    true = None if lambda_I is None else force_arrow(p_contact_I, np.asarray(lambda_I, float)[:3], scale)
    return SceneState(
        in_plane_point(task.plane, p_d_t),
        bound_rectangle(task.plane, p_d_t, task.M_lo_p, task.M_hi_p),
        measured,
        true,
    )
