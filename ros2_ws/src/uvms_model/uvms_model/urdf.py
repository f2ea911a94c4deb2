"""Generate the URDF of the UVMS (kinematics, inertia, joint limits, simple visuals) from the parameters
the Pinocchio engine uses.

Frames (uvms_model.frames): the root link is ``base_link`` (REP 103: x forward, y left, z up), massless,
with the vehicle body {B} = ``base_link_frd`` (x forward, y right, z down; the model's frame) as its
fixed child (a half turn about x, the REP 105 marine convention); the arm hangs from ``base_link_frd``;
``tool`` = {E} and ``ft_sensor`` = {S} are fixed frames of the last link. The arm joints are named
``frames.joint_names(n)``, joint_1 .. joint_n (what the simulator's JointState carries). The floating
base is not in the URDF: a viewer gets world -> base_link from /tf; Pinocchio adds a free-flyer when
loading (its configuration is then the pose of base_link, not of base_link_frd).

Visuals (for viewers only; not used by the model): the hull is a box with the thrusters' footprint and
the vehicle's displaced volume, centred on the centre of buoyancy; each arm body is a cylinder along its
segment (joint to next joint; the base housing from its origin through its centre of mass) holding the
body's displaced volume; the F/T sensor a disc, the tool a probe from the sensor to the tip.
Hydrodynamics (added mass, drag, buoyancy) are not representable in plain URDF and are not included.

Joint limits are an input (``JointLimits``): the parameter file's arm.joint_lower/upper are vendor SDK
ranges in another joint zero (informational), so the caller passes the limits the run enforces
(uvms_scenario.robot_description takes them from the scenario).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .frames import (
    FRAME_ARM_BASE,
    FRAME_BASE_FLU,
    FRAME_BODY,
    FRAME_SENSOR,
    FRAME_TOOL,
    R_FLU_FRD,
    joint_names,
)
from .model import R_A_VENDOR0, arm_geometry
from .model_params import ModelParams

ROBOT_NAME = "bluerov2_heavy_alpha5"
# [ours] display-only sizes the parameter file does not give
PROBE_RADIUS = 0.006  # m, tool probe from the F/T sensor to the tip
TIP_RADIUS = 0.01  # m, sphere at the tool tip
SENSOR_THICKNESS = 0.012  # m, F/T sensor disc along x_S (its radius: the last link's)
MATERIALS = {
    "hull": (0.15, 0.35, 0.75, 1.0),
    "arm": (0.55, 0.55, 0.58, 1.0),
    "sensor": (0.85, 0.2, 0.15, 1.0),
    "tool": (0.95, 0.6, 0.1, 1.0),
}


@dataclass(frozen=True)
class JointLimits:
    """Limits of the n arm joints (model joint convention): position rad, effort N m, velocity rad/s."""

    lower: np.ndarray  # (n,)
    upper: np.ndarray  # (n,)
    effort: np.ndarray  # (n,)
    velocity: np.ndarray  # (n,)

    def __post_init__(self):
        n = np.size(self.lower)
        for name in ("lower", "upper", "effort", "velocity"):
            a = np.array(getattr(self, name), dtype=float)
            if a.shape != (n,) or n == 0 or not np.all(np.isfinite(a)):
                raise ValueError(f"JointLimits.{name}: expected {n or 'one or more'} finite values, got {a}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if np.any(self.lower >= self.upper):
            raise ValueError(f"JointLimits: lower {self.lower} must be < upper {self.upper}")
        if np.any(self.effort <= 0.0) or np.any(self.velocity <= 0.0):
            raise ValueError("JointLimits: effort and velocity limits must be > 0")


def _f(x):
    return " ".join(f"{v:.12g}" for v in x)


def _origin(R, p):
    return f'<origin xyz="{_f(p)}" rpy="{_f(pin.rpy.matrixToRpy(np.asarray(R, float)))}"/>'


def _inertial(m, c, I):
    return (
        f'    <inertial>\n      <origin xyz="{_f(c)}" rpy="0 0 0"/>\n      <mass value="{m:.12g}"/>\n'
        f'      <inertia ixx="{I[0, 0]:.12g}" ixy="{I[0, 1]:.12g}" ixz="{I[0, 2]:.12g}" '
        f'iyy="{I[1, 1]:.12g}" iyz="{I[1, 2]:.12g}" izz="{I[2, 2]:.12g}"/>\n    </inertial>\n'
    )


def _visual(R, p, geometry, material):
    return (
        f"    <visual>\n      {_origin(R, p)}\n      <geometry>{geometry}</geometry>\n"
        f'      <material name="{material}"/>\n    </visual>\n'
    )


def _z_along(u):
    """A rotation whose z axis is the unit vector u."""
    ref = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(ref, u)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


def _segment_cylinder(a, b, volume, material):
    """Visual: a cylinder from point a to point b (link frame) holding the displaced volume."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    length = float(np.linalg.norm(b - a))
    if length < 1e-6:
        return ""
    radius = float(np.sqrt(volume / (np.pi * length)))
    return _visual(
        _z_along((b - a) / length),
        0.5 * (a + b),
        f'<cylinder radius="{radius:.6g}" length="{length:.6g}"/>',
        material,
    )


def _link(name, inertial="", visual=""):
    if not inertial and not visual:
        return [f'  <link name="{name}"/>']
    return [f'  <link name="{name}">', (inertial + visual).rstrip("\n"), "  </link>"]


def _fixed(name, parent, child, R, p):
    return [
        f'  <joint name="{name}" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
        "    " + _origin(R, p),
        "  </joint>",
    ]


def hull_box(params: ModelParams):
    """(size (3,), centre_B (3,)) of the hull box: the thrusters' x/y footprint, height from the
    displaced volume, centred on the centre of buoyancy."""
    pos = params.thrusters.positions_B
    lx, ly = 2.0 * float(np.max(np.abs(pos[:, 0]))), 2.0 * float(np.max(np.abs(pos[:, 1])))
    return np.array([lx, ly, params.vehicle.volume / (lx * ly)]), params.vehicle.r_b_B.copy()


def link_names(params: ModelParams) -> tuple:
    """URDF link names of the n moving arm bodies (child links of joint_names(n), in order)."""
    return tuple(f"link{j + 1}_{params.arm.bodies[j + 1].name}" for j in range(params.arm.n_joints))


def generate_urdf(params: ModelParams, limits: JointLimits) -> str:
    """URDF string: base_link -> base_link_frd (vehicle) -> arm_base -> link1..linkn (revolute z,
    joint_1..joint_n) -> tool, ft_sensor; n = params.arm.n_joints, the length of the limits."""
    geo = arm_geometry(params, link_added_mass=False)
    v, arm = params.vehicle, params.arm
    n = arm.n_joints
    if limits.lower.shape != (n,):
        raise ValueError(f"JointLimits: {limits.lower.size} joints, the arm has {n}")
    size, centre = hull_box(params)
    out = [
        '<?xml version="1.0"?>',
        "<!-- GENERATED by uvms_scenario.robot_description (uvms_model.urdf) from the YAML parameters; "
        "do not edit. -->",
        f'<robot name="{ROBOT_NAME}">',
    ]
    for name, rgba in MATERIALS.items():
        out.append(f'  <material name="{name}"><color rgba="{_f(rgba)}"/></material>')
    out += _link(FRAME_BASE_FLU)
    out += _fixed(f"{FRAME_BODY}_joint", FRAME_BASE_FLU, FRAME_BODY, R_FLU_FRD, np.zeros(3))
    out += _link(
        FRAME_BODY,
        _inertial(v.mass, v.r_g_B, v.inertia_B),
        _visual(np.eye(3), centre, f'<box size="{_f(size)}"/>', "hull"),
    )
    R_B0 = arm.mount_R_BA @ R_A_VENDOR0
    b0 = arm.bodies[0]
    # base housing: frame = vendor base frame at the mount
    out += _link(
        FRAME_ARM_BASE,
        _inertial(b0.mass, b0.com, b0.inertia),
        _segment_cylinder(np.zeros(3), 2.0 * b0.com, b0.volume, "arm"),
    )
    out += _fixed("arm_mount", FRAME_BODY, FRAME_ARM_BASE, R_B0, arm.mount_p_B)
    parent = FRAME_ARM_BASE
    names = link_names(params)
    for j, joint in enumerate(joint_names(n)):
        R, p = geo["joint_placements"][j]
        if j == 0:  # placement given in {B}; express in the arm_base frame
            R, p = R_B0.T @ R, R_B0.T @ (p - arm.mount_p_B)
        m, c, I = geo["link_inertia"][j]
        # segment: this joint to the next one (the last link: to the F/T sensor)
        end = geo["joint_placements"][j + 1][1] if j + 1 < n else geo["sensor"][1]
        out += _link(
            names[j], _inertial(m, c, I), _segment_cylinder(np.zeros(3), end, arm.bodies[j + 1].volume, "arm")
        )
        out += [
            f'  <joint name="{joint}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{names[j]}"/>',
            "    " + _origin(R, p),
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{limits.lower[j]:.12g}" upper="{limits.upper[j]:.12g}" '
            f'effort="{limits.effort[j]:.12g}" velocity="{limits.velocity[j]:.12g}"/>',
            "  </joint>",
        ]
        parent = names[j]
    last = arm.bodies[n]
    last_len = float(np.linalg.norm(geo["sensor"][1]))
    disc_radius = float(np.sqrt(last.volume / (np.pi * last_len)))
    along_x = pin.rpy.rpyToMatrix(0.0, np.pi / 2, 0.0)  # z of the cylinder along x_S / x_E
    offset = params.tool.sensor_offset
    sensor_visual = _visual(
        along_x,
        np.zeros(3),
        f'<cylinder radius="{disc_radius:.6g}" length="{SENSOR_THICKNESS:.6g}"/>',
        "sensor",
    )
    tool_visual = _visual(
        along_x,
        np.array([-0.5 * offset, 0.0, 0.0]),
        f'<cylinder radius="{PROBE_RADIUS:.6g}" length="{offset:.6g}"/>',
        "tool",
    ) + _visual(np.eye(3), np.zeros(3), f'<sphere radius="{TIP_RADIUS:.6g}"/>', "tool")
    for frame, key, visual in ((FRAME_TOOL, "tool", tool_visual), (FRAME_SENSOR, "sensor", sensor_visual)):
        R, p = geo[key]
        out += _link(frame, "", visual)
        out += _fixed(f"{frame}_fixed", parent, frame, R, p)
    out.append("</robot>")
    return "\n".join(out) + "\n"
