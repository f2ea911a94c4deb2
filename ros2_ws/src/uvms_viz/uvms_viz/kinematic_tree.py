"""The kinematic tree of a URDF and its transforms (what robot_state_publisher computes), pure numpy.

``KinematicTree.from_urdf(text)`` reads the joints (fixed and revolute; origin xyz/rpy, axis) of a URDF;
``static_transforms()`` gives the fixed joints (published once on /tf_static), ``joint_transforms(q)``
the revolute ones at joint positions q (in the tree's joint order, on /tf), ``vehicle_transform`` the
floating base from the vehicle pose. A Transform maps child coordinates to parent coordinates:
x_P = R_PC x_C + p_C_P.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Transform:
    parent: str
    child: str
    R_PC: np.ndarray  # (3, 3) child axes in the parent frame
    p_C_P: np.ndarray  # (3,) child origin in the parent frame, m

    def compose(self, other: Transform) -> Transform:
        """self (P <- C) followed by other (C <- D): P <- D."""
        if other.parent != self.child:
            raise ValueError(f"cannot compose {self.parent}<-{self.child} with {other.parent}<-{other.child}")
        return Transform(
            self.parent, other.child, self.R_PC @ other.R_PC, self.R_PC @ other.p_C_P + self.p_C_P
        )


@dataclass(frozen=True)
class JointSpec:
    name: str
    kind: str  # "fixed" | "revolute" | "continuous"
    parent: str
    child: str
    R_PJ: np.ndarray  # (3, 3) joint frame at zero position, in the parent link
    p_J_P: np.ndarray  # (3,)
    axis_J: np.ndarray  # (3,) unit rotation axis in the joint frame


def rotation_rpy(roll, pitch, yaw) -> np.ndarray:
    """URDF rpy (fixed axes x, y, z): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_axis_angle(axis, angle) -> np.ndarray:
    """Rodrigues: rotation by angle (rad) about the unit vector axis."""
    k = np.asarray(axis, float)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def rotation_from_quaternion(quat_xyzw) -> np.ndarray:
    x, y, z, w = (float(v) for v in quat_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_from_rotation(R) -> np.ndarray:
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix (Shepperd's method)."""
    # plain floats: nine element reads of a numpy array cost more than the arithmetic
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(R, float).tolist()
    t = r00 + r11 + r22
    if t > 0.0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = [(r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s]
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q = [0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s]
    elif r11 >= r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        q = [(r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q = [(r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s]
    n = math.sqrt(sum(v * v for v in q))
    if q[3] < 0.0:
        n = -n
    return np.array([v / n for v in q])


def _floats(text, default):
    return np.array([float(v) for v in text.split()]) if text else np.array(default, float)


@dataclass(frozen=True)
class KinematicTree:
    root: str
    joints: tuple  # JointSpec, in document order

    @classmethod
    def from_urdf(cls, text: str) -> KinematicTree:
        """The joints of a URDF; ValueError for an unsupported joint type or a tree without one root."""
        robot = ET.fromstring(text)
        joints = []
        for j in robot.findall("joint"):
            kind = j.get("type")
            if kind not in ("fixed", "revolute", "continuous"):
                raise ValueError(f"joint {j.get('name')!r}: type {kind!r} not supported")
            origin = j.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else "", [0.0, 0.0, 0.0])
            rpy = _floats(origin.get("rpy") if origin is not None else "", [0.0, 0.0, 0.0])
            axis = j.find("axis")
            a = _floats(axis.get("xyz") if axis is not None else "", [1.0, 0.0, 0.0])
            joints.append(
                JointSpec(
                    j.get("name"),
                    kind,
                    j.find("parent").get("link"),
                    j.find("child").get("link"),
                    rotation_rpy(*rpy),
                    xyz,
                    a / np.linalg.norm(a),
                )
            )
        links = [link.get("name") for link in robot.findall("link")]
        roots = sorted(set(links) - {j.child for j in joints})
        if len(roots) != 1:
            raise ValueError(f"URDF must have exactly one root link, found {roots}")
        return cls(roots[0], tuple(joints))

    @property
    def moving_joints(self) -> tuple:
        return tuple(j for j in self.joints if j.kind != "fixed")

    @property
    def joint_names(self) -> tuple:
        return tuple(j.name for j in self.moving_joints)

    def static_transforms(self) -> list:
        return [Transform(j.parent, j.child, j.R_PJ, j.p_J_P) for j in self.joints if j.kind == "fixed"]

    def joint_transforms(self, q) -> list:
        """Transforms of the moving joints at positions q (rad, order of joint_names)."""
        q = np.asarray(q, float)
        if q.shape != (len(self.moving_joints),):
            raise ValueError(f"expected {len(self.moving_joints)} joint positions, got shape {q.shape}")
        return [
            Transform(j.parent, j.child, j.R_PJ @ rotation_axis_angle(j.axis_J, qi), j.p_J_P)
            for j, qi in zip(self.moving_joints, q.tolist())
        ]

    def lookup(self, transforms, parent: str, child: str) -> Transform:
        """Compose a chain of transforms (as a tf buffer would) from parent down to child."""
        by_child = {t.child: t for t in transforms}
        chain = []
        frame = child
        while frame != parent:
            if frame not in by_child:
                raise ValueError(f"no transform chain from {parent} to {child}")
            chain.append(by_child[frame])
            frame = by_child[frame].parent
        out = Transform(parent, parent, np.eye(3), np.zeros(3))
        for t in reversed(chain):
            out = out.compose(t)
        return out


def vehicle_transform(world: str, base: str, p_B_I, quat_IB, R_BF) -> Transform:
    """world -> base transform of the floating base, from the pose (p_B_I, quat_IB xyzw) of the body frame
    {B} and the fixed rotation R_BF of the base frame's axes in {B} (same origin)."""
    return Transform(
        world, base, rotation_from_quaternion(quat_IB) @ np.asarray(R_BF, float), np.asarray(p_B_I, float)
    )
