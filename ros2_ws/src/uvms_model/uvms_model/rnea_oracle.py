"""Independent pure-numpy rigid-body oracle (Featherstone RNEA) for tests. Not on the hot path.

Shares only the parameter-derived geometry (arm_geometry) with the Pinocchio engine; the spatial algebra,
kinematics and recursion are written here from scratch. Spatial vectors are [linear; angular] in the
body frame of each body.
"""

from __future__ import annotations

import numpy as np

from .model import arm_geometry


def _S(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_to_R(qxyzw):
    x, y, z, w = qxyzw / np.linalg.norm(qxyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def spatial_inertia(m, c, I_c):
    Sc = _S(c)
    out = np.zeros((6, 6))
    out[:3, :3] = m * np.eye(3)
    out[:3, 3:] = -m * Sc
    out[3:, :3] = m * Sc
    out[3:, 3:] = I_c - m * Sc @ Sc
    return out


class RigidBodyOracle:
    def __init__(self, params, link_added_mass=False):
        geo = arm_geometry(params, link_added_mass=link_added_mass)
        self.place = geo["joint_placements"]
        self.I6 = [spatial_inertia(*geo["vehicle_inertia"])] + [
            spatial_inertia(*x) for x in geo["link_inertia"]
        ]
        self.tool = geo["tool"]
        self.n = len(self.place)  # arm joints

    def poses(self, q):
        """World poses (R, p) of the vehicle and the n joint frames."""
        R = quat_to_R(q[3:7])
        p = q[:3].copy()
        out = [(R, p)]
        for j in range(self.n):
            Rp, pp = self.place[j]
            p = p + R @ pp
            R = R @ Rp @ _rz(q[7 + j])
            out.append((R, p))
        return out

    def tool_pose(self, q):
        R3, p3 = self.poses(q)[-1]
        Rt, pt = self.tool
        return p3 + R3 @ pt, R3 @ Rt

    def rnea(self, q, zeta, zeta_dot):
        """Inverse dynamics without gravity: M zeta_dot + C zeta (6 + n,)."""
        n = self.n
        v = [None] * (n + 1)
        a = [None] * (n + 1)
        f = [None] * (n + 1)
        v[0] = zeta[:6].copy()
        a[0] = zeta_dot[:6].copy()
        Xs = []
        for j in range(n):
            Rp, p = self.place[j]
            R = Rp @ _rz(q[7 + j])
            Xs.append((R, p))
            vp, ap = v[j], a[j]
            # motion transform parent -> child
            vl = R.T @ (vp[:3] + np.cross(vp[3:], p))
            vw = R.T @ vp[3:]
            al = R.T @ (ap[:3] + np.cross(ap[3:], p))
            aw = R.T @ ap[3:]
            qd, qdd = zeta[6 + j], zeta_dot[6 + j]
            vc = np.concatenate([vl, vw + np.array([0.0, 0.0, qd])])
            # a = X a_p + S qdd + v x S qd
            s = np.array([0, 0, 0, 0, 0, 1.0])
            crs = np.concatenate(
                [np.cross(vc[3:], s[:3] * qd) + np.cross(vc[:3], s[3:] * qd), np.cross(vc[3:], s[3:] * qd)]
            )
            ac = np.concatenate([al, aw]) + s * qdd + crs
            v[j + 1], a[j + 1] = vc, ac
        for i in range(n + 1):
            h = self.I6[i] @ v[i]
            fx = np.concatenate(
                [np.cross(v[i][3:], h[:3]), np.cross(v[i][3:], h[3:]) + np.cross(v[i][:3], h[:3])]
            )
            f[i] = self.I6[i] @ a[i] + fx
        tau = np.zeros(6 + n)
        for j in range(n - 1, -1, -1):
            fc = f[j + 1]
            tau[6 + j] = fc[5]
            R, p = Xs[j]
            fl = R @ fc[:3]
            fa = R @ fc[3:] + np.cross(p, fl)
            f[j] = f[j] + np.concatenate([fl, fa])
        tau[:6] = f[0]
        return tau

    def mass_matrix(self, q):
        nv = 6 + self.n
        M = np.zeros((nv, nv))
        z = np.zeros(nv)
        for k in range(nv):
            e = np.zeros(nv)
            e[k] = 1.0
            M[:, k] = self.rnea(q, z, e)
        return M

    def bias(self, q, zeta):
        return self.rnea(q, zeta, np.zeros(6 + self.n))
