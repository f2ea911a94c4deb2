"""UVMS kinematics and dynamics (paper eq. (7)) on top of Pinocchio (rigid body) + numpy (hydrodynamics).

Conventions (docs/core-api.md): q = [p_I(3), quat_IB xyzw(4), q_m(n)], zeta = [nu_B(6) = (u,v,w,p,q,r);
qdot_m(n)], tau dual to zeta; n = params.arm.n_joints (nq = 7 + n, nv = 6 + n; the shapes below are for
the default robot's n = 4: (10,), (10,10)). {I} z down, gravity +z_I. J(q) maps zeta to [v_e_I; omega_e_I].

Model (all on the left-hand side of paper eq. (7)):
  M(q)  = M_RB(q) (rigid bodies, links augmented by an isotropic added mass, see README)
          + diag(M_A) on the vehicle block (Fossen diagonal added mass about the origin of {B}).
  c     = C_RB(q, zeta) zeta + C_A(nu_r) nu_r                    (Fossen relative-velocity form)
  d     = D(nu_r) nu_r (linear + quadratic, vehicle)  + link quadratic drag at the link COBs
  g(q)  = generalized weight (at every COG) + buoyancy (at every COB)
with zeta_rel = zeta - zeta_c, zeta_c = [R_IB^T v_current_I; 0; 0] (a uniform irrotational current moves
every point of the system at v_current_I, so zeta_rel gives every body's velocity relative to the water).
Added mass on the relative acceleration (Fossen 2011, relative-velocity form), when the current's
acceleration a_current_I = d/dt v_current_I is supplied (a_current_I=None: the term is not modelled):
  M_A nu_r_dot = M_A nu_dot - M_A nu_c_dot,  nu_c_dot = [R_IB^T a_c - omega_B x (R_IB^T v_c); 0]  (vehicle)
  link k (isotropic point added mass m_a,k at its COB): -m_a,k (a_cob,k - a_c)
so the generalized current-inertia force tau_c = [M_A,lin nu_c_dot,lin; 0; 0] + sum_k J_cob,k^T m_a,k a_c
is moved to the left-hand side as -tau_c (inside c of terms(), subtracted in hydro_restoring()).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .frames import joint_names
from .model_params import ModelParams


@dataclass
class DynamicsTerms:
    """All terms of paper eq. (7) at one (q, zeta, v_current_I). Arrays are owned by the caller."""

    M: np.ndarray  # (10,10) generalized inertia, SPD
    c: np.ndarray  # (10,) C_RB(zeta) zeta + C_A(nu_r) nu_r [- tau_c if a_current_I given] (module doc)
    d: np.ndarray  # (10,) D(q,zeta_rel) zeta_rel
    g: np.ndarray  # (10,) weight + buoyancy
    J: np.ndarray  # (6,10) end-effector geometric Jacobian, [v_e_I; omega_e_I]
    p_e_I: np.ndarray  # (3,) tool tip position in {I}, m
    R_IE: np.ndarray  # (3,3) tool frame attitude


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _floats3(v):
    """A 3-vector as 3 Python floats (fast for ndarrays: hot path)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    return [float(v[0]), float(v[1]), float(v[2])]


def _rot_T_rows(q):
    """R_IB^T as 9 floats (row-major) from the unit quaternion q[3:7] = (x, y, z, w) (hot path)."""
    x, y, z, w = q[3:7].tolist()
    return (
        1 - 2 * (y * y + z * z),
        2 * (x * y + z * w),
        2 * (x * z - y * w),
        2 * (x * y - z * w),
        1 - 2 * (x * x + z * z),
        2 * (y * z + x * w),
        2 * (x * z + y * w),
        2 * (y * z - x * w),
        1 - 2 * (x * x + y * y),
    )


def _mat3_vec(r, v):
    """(r00 .. r22 row-major) @ v as 3 floats, same operation order as _current_twist."""
    a, b, c = v
    return (r[0] * a + r[1] * b + r[2] * c, r[3] * a + r[4] * b + r[5] * c, r[6] * a + r[7] * b + r[8] * c)


def _any3(v) -> bool:
    """True if 3 floats have a nonzero entry."""
    return v[0] != 0.0 or v[1] != 0.0 or v[2] != 0.0


def _dh_tail(d, a, alpha):
    """DH part after the joint rotation: Tz(d) Tx(a) Rx(alpha), as (R, p)."""
    return _rx(alpha), np.array([a, 0.0, d])


R_A_VENDOR0 = _ry(-np.pi / 2)  # [ours] vendor base-link frame -> arm base frame {A} (see YAML)
# tool frame {E} axes expressed in the wrist joint frame (z = wrist axis, jaws along -z):
# x_E = -z (approach), y_E = +y, z_E = +x  (right-handed)
R_P3_E = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def arm_geometry(params: ModelParams, link_added_mass: bool = True):
    """Kinematic tree description shared by the Pinocchio engine and the numpy oracle.

    Returns dict with: 'joint_placements' list of n (R, p) of joint j's frame (at q_m[j]=0) in its parent
    frame (parent of joint 0 is {B}); 'vehicle_inertia' (m, c, I) in {B} including the fixed base link;
    'link_inertia' list of n (m, c, I) in joint frames (optionally augmented with link added mass);
    'tool' (R, p) of {E} in the last joint's frame; 'sensor' (R, p) of {S} in it;
    'cob' list of n COB positions, 'volume', 'mass', 'com' lists (true values, not augmented).
    n = params.arm.n_joints.
    """
    arm = params.arm
    dh = arm.dh
    n = arm.n_joints
    R_BA, p_BA = arm.mount_R_BA, arm.mount_p_B
    placements = []
    # joint 0: at {A}, rotated by theta_offset0 about z_A
    placements.append((R_BA @ _rz(dh[0, 1]), p_BA.copy()))
    for j in range(1, n):
        R_t, p_t = _dh_tail(dh[j - 1, 0], dh[j - 1, 2], dh[j - 1, 3])
        placements.append((R_t @ _rz(dh[j, 1]), p_t))
    # tool tip in the last joint's frame: wrist point at Tz(d), then tool_length further along -z (jaw axis)
    d3 = dh[n - 1, 0]
    L = params.tool.tool_length
    tool = (R_P3_E.copy(), np.array([0.0, 0.0, d3 - L]))
    sensor = (R_P3_E.copy(), np.array([0.0, 0.0, d3 - L + params.tool.sensor_offset]))

    rho = params.environment.rho
    v = params.vehicle
    b0 = arm.bodies[0]
    # vehicle + fixed base link combined (about {B} origin)
    R_B0 = R_BA @ R_A_VENDOR0
    m_v, c_v, I_v = v.mass, v.r_g_B, v.inertia_B
    m_0, c_0, I_0 = b0.mass, p_BA + R_B0 @ b0.com, R_B0 @ b0.inertia @ R_B0.T
    m_tot = m_v + m_0
    c_tot = (m_v * c_v + m_0 * c_0) / m_tot

    def shift(I, m, c_from, c_to):
        r = c_from - c_to
        return I + m * (r @ r * np.eye(3) - np.outer(r, r))

    I_tot = shift(I_v, m_v, c_v, c_tot) + shift(I_0, m_0, c_0, c_tot)
    links = []
    for k in range(1, n + 1):
        b = arm.bodies[k]
        m, c, I = b.mass, b.com.copy(), b.inertia.copy()
        if link_added_mass and arm.link_added_mass_coeff > 0.0:
            ma = arm.link_added_mass_coeff * rho * b.volume
            mt = m + ma
            ct = (m * c + ma * b.cob) / mt
            I = shift(I, m, c, ct) + shift(np.zeros((3, 3)), ma, b.cob, ct)
            m, c = mt, ct
        links.append((m, c, I))
    return {
        "joint_placements": placements,
        "vehicle_inertia": (m_tot, c_tot, I_tot),
        "link_inertia": links,
        "tool": tool,
        "sensor": sensor,
        # gravity/buoyancy points: body 0 = vehicle + base link, in {B}
        "weights": [(m_v, c_v), (m_0, c_0)],
        "buoyancies": [(rho * v.volume, v.r_b_B), (rho * b0.volume, p_BA + R_B0 @ b0.cob)],
        "link_mass_com": [(arm.bodies[k].mass, arm.bodies[k].com) for k in range(1, n + 1)],
        "link_buoy_cob": [(rho * arm.bodies[k].volume, arm.bodies[k].cob) for k in range(1, n + 1)],
    }


def _build_pin(geo, body_mc, gravity_z):
    """Pinocchio model of the tree; body_mc = [(m, c, I) vehicle, n x (m, c, I) links]."""
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "vehicle")
    m, c, I = body_mc[0]
    model.appendBodyToJoint(
        jid, pin.Inertia(m, np.asarray(c, float), np.asarray(I, float)), pin.SE3.Identity()
    )
    parent = jid
    names = joint_names(len(geo["joint_placements"]))
    for j, (R, p) in enumerate(geo["joint_placements"]):
        jid = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(R, p), names[j])
        m, c, I = body_mc[j + 1]
        model.appendBodyToJoint(
            jid, pin.Inertia(m, np.asarray(c, float), np.asarray(I, float)), pin.SE3.Identity()
        )
        parent = jid
    model.gravity = pin.Motion(np.array([0.0, 0.0, gravity_z]), np.zeros(3))
    return model


class UVMSModel:
    """UVMS plant model. Construct once (precomputes Pinocchio models); methods are the hot path.

    Flags (for tests / ablations): added_mass (vehicle M_A and link added mass), damping (vehicle and link
    drag), restoring (weight and buoyancy).
    """

    def __init__(
        self, params: ModelParams, added_mass: bool = True, damping: bool = True, restoring: bool = True
    ):
        self.params = params
        self.added_mass = added_mass
        self.damping = damping
        self.use_restoring = restoring
        env = params.environment
        geo = arm_geometry(params, link_added_mass=added_mass)
        self.geometry = geo
        n = self.n_joints = params.arm.n_joints
        self.nq, self.nv = 7 + n, 6 + n
        nv = self.nv
        # inertia model (gravity handled separately): rigid bodies (+ link added mass)
        self.pmodel = _build_pin(geo, [geo["vehicle_inertia"]] + geo["link_inertia"], 0.0)
        R, p = geo["tool"]
        # Pinocchio joint ids: 0 the universe, 1 the vehicle, 2 .. n + 1 the arm's joints
        self.fid_tool = self.pmodel.addFrame(
            pin.Frame("tool", n + 1, 0, pin.SE3(R, p), pin.FrameType.OP_FRAME)
        )
        R, p = geo["sensor"]
        self.fid_sensor = self.pmodel.addFrame(
            pin.Frame("ft_sensor", n + 1, 0, pin.SE3(R, p), pin.FrameType.OP_FRAME)
        )
        # link COB frames (drag application points), axes of the link frame
        self.fid_cob = []
        for k in range(n):
            cob = params.arm.bodies[k + 1].cob
            self.fid_cob.append(
                self.pmodel.addFrame(
                    pin.Frame(f"cob{k + 1}", k + 2, 0, pin.SE3(np.eye(3), cob), pin.FrameType.OP_FRAME)
                )
            )
        self.pdata = self.pmodel.createData()
        # weight model: true masses at COGs, gravity +z (down); buoyancy model: rho V at COBs, gravity -z
        zero_I = np.zeros((3, 3))
        wv = geo["weights"]
        m_w = wv[0][0] + wv[1][0]
        c_w = (wv[0][0] * wv[0][1] + wv[1][0] * wv[1][1]) / m_w
        self.wmodel = _build_pin(
            geo, [(m_w, c_w, zero_I)] + [(m, c, zero_I) for m, c in geo["link_mass_com"]], env.g
        )
        bv = geo["buoyancies"]
        m_b = bv[0][0] + bv[1][0]
        c_b = (bv[0][0] * bv[0][1] + bv[1][0] * bv[1][1]) / m_b
        self.bmodel = _build_pin(
            geo, [(m_b, c_b, zero_I)] + [(m, c, zero_I) for m, c in geo["link_buoy_cob"]], -env.g
        )
        self.wdata = self.wmodel.createData()
        self.bdata = self.bmodel.createData()
        # current-inertia model: the isotropic link added masses m_a,k as point masses at the link COBs (no
        # vehicle mass, no gravity). rnea(q, 0, [R_IB^T a_c; 0]) = sum_k J_cob,k^T m_a,k a_c: the generalized
        # force of the water's acceleration on the link added mass (the same points as in pmodel).
        ca = params.arm.link_added_mass_coeff if added_mass else 0.0
        self.link_added_mass = np.array([ca * env.rho * params.arm.bodies[k].volume for k in range(1, n + 1)])
        self._link_ma = bool(np.any(self.link_added_mass > 0.0))
        self.cmodel = _build_pin(
            geo,
            [(0.0, np.zeros(3), zero_I)]
            + [(self.link_added_mass[k], params.arm.bodies[k + 1].cob, zero_I) for k in range(n)],
            0.0,
        )
        self.cdata = self.cmodel.createData()

        v = params.vehicle
        self.M_A_diag = v.added_mass.copy() if added_mass else np.zeros(6)
        # Vehicle added mass: diagonal in body-twist coordinates = Pinocchio 'armature' of the free-flyer
        # DOFs (crba adds it to diag(M), aba inverts the full M): exact, and keeps aba O(n) on the hot path.
        arm_v = np.zeros(nv)
        arm_v[:6] = self.M_A_diag
        arm_v[6:] = params.arm.joint_armature
        self.pmodel.armature = arm_v
        self.pdata = self.pmodel.createData()
        self.adata = self.pmodel.createData()  # separate data for aba (does not clobber pdata.J)
        self._il = np.tril_indices(nv, -1)
        # flat positions of the strict lower triangle and of its mirror (M symmetrised by one take/put)
        self._il_flat = np.ravel_multi_index(self._il, (nv, nv))
        self._iu_flat = np.ravel_multi_index(self._il[::-1], (nv, nv))
        self._MA_list = self.M_A_diag.tolist()
        self.D_lin = v.linear_damping.copy() if damping else np.zeros(6)
        self.D_quad = v.quadratic_damping.copy() if damping else np.zeros(6)
        # link drag: per-axis 0.5 rho Cd A, stacked for the n moving links (3n,)
        k = [
            0.5 * env.rho * params.arm.bodies[i].drag_cd * params.arm.bodies[i].drag_area
            for i in range(1, n + 1)
        ]
        self.link_drag_k = np.concatenate(k) if damping else np.zeros(3 * n)
        # drag as one map: rows 0..6n-1 the n link-COB frame Jacobians (link axes, [linear; angular], filled
        # per call), rows 6n..6n+5 [I 0] (the vehicle's nu); per row force (D_lin + D_quad |v|) v with
        # D_lin = 0 on the link rows and no drag on their angular rows
        self._Jd = np.zeros((6 * n + 6, nv))
        self._Jd[6 * n :, :6] = np.eye(6)
        self._drag_lin = np.concatenate([np.zeros(6 * n), self.D_lin])
        self._drag_quad = np.zeros(6 * n + 6)
        for k in range(n):
            self._drag_quad[6 * k : 6 * k + 3] = self.link_drag_k[3 * k : 3 * k + 3]
        self._drag_quad[6 * n :] = self.D_quad
        self._cob_rows = tuple((slice(6 * k, 6 * k + 6), fid) for k, fid in enumerate(self.fid_cob))
        self._zeros6 = np.zeros(6)
        self._zeros_nv = np.zeros(nv)
        self._zeros_joints = (0.0,) * n  # the joint entries of a vehicle-only generalized vector
        self._LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._LOCAL = pin.ReferenceFrame.LOCAL

    def fork(self) -> UVMSModel:
        """Shallow copy sharing the (immutable) Pinocchio models but with private data buffers, so that two
        users (e.g. plant and controller) never clobber each other's cached kinematics."""
        import copy

        other = copy.copy(self)
        other.pdata = self.pmodel.createData()
        other.adata = self.pmodel.createData()
        other.wdata = self.wmodel.createData()
        other.bdata = self.bmodel.createData()
        other.cdata = self.cmodel.createData()
        other._Jd = self._Jd.copy()
        return other

    # ------------------------------------------------------------------ kinematics
    def neutral(self) -> np.ndarray:
        q = np.zeros(self.nq)
        q[6] = 1.0
        return q

    def forward_kinematics(self, q):
        """Tool-tip pose: (p_e_I (3,) m, R_IE (3,3))."""
        pin.forwardKinematics(self.pmodel, self.pdata, q)
        oMf = pin.updateFramePlacement(self.pmodel, self.pdata, self.fid_tool)
        return oMf.translation.copy(), oMf.rotation.copy()

    def tool_pose_and_jacobian(self, q):
        """(p_e_I, R_IE, J): forward_kinematics(q) and jacobian(q) from one kinematics pass (the frame
        Jacobian computation also places the tool frame)."""
        J = pin.computeFrameJacobian(self.pmodel, self.pdata, q, self.fid_tool, self._LWA)
        oMf = self.pdata.oMf[self.fid_tool]
        return oMf.translation.copy(), oMf.rotation.copy(), J

    def sensor_pose(self, q):
        """F/T sensor frame pose: (p_S_I, R_IS)."""
        pin.forwardKinematics(self.pmodel, self.pdata, q)
        oMf = pin.updateFramePlacement(self.pmodel, self.pdata, self.fid_sensor)
        return oMf.translation.copy(), oMf.rotation.copy()

    def tool_and_sensor_pose(self, q):
        """(p_e_I, R_IE, p_S_I, R_IS): forward_kinematics(q) and sensor_pose(q) from one kinematics pass."""
        md, dd = self.pmodel, self.pdata
        pin.forwardKinematics(md, dd, q)
        oMe = pin.updateFramePlacement(md, dd, self.fid_tool)
        oMs = pin.updateFramePlacement(md, dd, self.fid_sensor)
        return oMe.translation.copy(), oMe.rotation.copy(), oMs.translation.copy(), oMs.rotation.copy()

    def jacobian(self, q):
        """Geometric Jacobian J (6,10): [v_e_I; omega_e_I] = J zeta (paper eq. (1))."""
        return pin.computeFrameJacobian(self.pmodel, self.pdata, q, self.fid_tool, self._LWA)

    def integrate_configuration(self, q, zeta, dt):
        """q_next = q (+) dt*zeta on SE(3) x R^n (exponential map of the body twist); quaternion
        renormalised."""
        qn = pin.integrate(self.pmodel, q, zeta * dt)
        quat = qn[3:7]
        quat *= 1.0 / math.sqrt(quat @ quat)
        return qn

    def difference(self, q0, q1):
        """Tangent vector dq (10,) with q1 = q0 (+) dq."""
        return pin.difference(self.pmodel, q0, q1)

    # ------------------------------------------------------------------ dynamics
    def _current_twist(self, q, v_current_I):
        """zeta_c (10,): generalized velocity that moves every point at v_current_I."""
        zc = np.zeros(self.nv)
        if v_current_I is not None:
            x, y, z, w = q[3:7].tolist()
            a, b, c = v_current_I[0], v_current_I[1], v_current_I[2]
            # zc[:3] = R_IB^T v_c, R_IB from the unit quaternion (x, y, z, w)
            zc[0] = (1 - 2 * (y * y + z * z)) * a + 2 * (x * y + z * w) * b + 2 * (x * z - y * w) * c
            zc[1] = 2 * (x * y - z * w) * a + (1 - 2 * (x * x + z * z)) * b + 2 * (y * z + x * w) * c
            zc[2] = 2 * (x * z + y * w) * a + 2 * (y * z - x * w) * b + (1 - 2 * (x * x + y * y)) * c
        return zc

    def current_inertia_force(self, q, zeta, v_current_I, a_current_I) -> np.ndarray:
        """tau_c (10,): generalized force of the water's acceleration on the added mass (right-hand side).

        Vehicle (relative-velocity form, irrotational uniform current, Fossen 2011): the body-frame current
        twist nu_c = [R_IB^T v_c; 0] has nu_c_dot = [R_IB^T a_c - omega_B x (R_IB^T v_c); 0], and
        M_A nu_r_dot = M_A nu_dot - M_A nu_c_dot, so tau_c[:6] = M_A nu_c_dot (diagonal M_A: only the
        linear block acts). Links: isotropic point added mass m_a,k at the COB, force -m_a,k (a_cob - a_c),
        so tau_c += sum_k J_cob,k^T m_a,k a_c. v_current_I None = zero; a_current_I (3,) m/s^2 in {I}.
        Not included (README): the Froude-Krylov pressure-gradient force rho V a_c on the displaced water.
        """
        rows = _rot_T_rows(q)
        vb = None if v_current_I is None else _mat3_vec(rows, _floats3(v_current_I))
        return self._current_inertia(rows, q, zeta[3:6].tolist(), vb, a_current_I)

    def _current_inertia(self, rows, q, omega_B, vb, a_current_I) -> np.ndarray:
        """current_inertia_force with rows = R_IB^T (9 floats), omega_B = zeta[3:6] (3 floats) and
        vb = R_IB^T v_c (3 floats or None)."""
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rows
        a0, a1, a2 = a_current_I if isinstance(a_current_I, (list, tuple)) else _floats3(a_current_I)
        ab0 = r00 * a0 + r01 * a1 + r02 * a2  # R_IB^T a_c
        ab1 = r10 * a0 + r11 * a1 + r12 * a2
        ab2 = r20 * a0 + r21 * a1 + r22 * a2
        links = None
        if self._link_ma and (a0 != 0.0 or a1 != 0.0 or a2 != 0.0):
            # links: base linear acceleration R_IB^T a_c, no rotation, joints still: every point at a_c
            acc = np.array([ab0, ab1, ab2, 0.0, 0.0, 0.0, *self._zeros_joints])
            links = pin.rnea(self.cmodel, self.cdata, q, self._zeros_nv, acc)
        if vb is not None:
            vb0, vb1, vb2 = vb
            p, qq, r = omega_B
            ab0 -= qq * vb2 - r * vb1  # - omega_B x v_c^B
            ab1 -= r * vb0 - p * vb2
            ab2 -= p * vb1 - qq * vb0
        m = self._MA_list
        vehicle = np.array([m[0] * ab0, m[1] * ab1, m[2] * ab2, 0.0, 0.0, 0.0, *self._zeros_joints])
        return vehicle if links is None else links + vehicle

    def _added_mass_coriolis(self, nu):
        """C_A(nu) nu for diagonal added mass (Fossen 2011, eq. 6.43); (6,)."""
        a0, a1, a2, a3, a4, a5 = self._MA_list
        u, v, w, p, q, r = nu.tolist()
        X, Y, Z = a0 * u, a1 * v, a2 * w  # A11 nu_1
        K, Mm, N = a3 * p, a4 * q, a5 * r  # A22 nu_2
        # C_A nu = [-S(A11 nu1) nu2 ; -S(A11 nu1) nu1 - S(A22 nu2) nu2]
        #        = [nu2 x A11 nu1; nu1 x A11 nu1 + nu2 x A22 nu2]
        return np.array(
            [
                q * Z - r * Y,
                r * X - p * Z,
                p * Y - q * X,
                v * Z - w * Y + q * N - r * Mm,
                w * X - u * Z + r * K - p * N,
                u * Y - v * X + p * Mm - q * K,
            ]
        )

    def added_mass_coriolis_matrix(self, nu):
        """C_A(nu) (6,6), skew-symmetric (Fossen 2011 eq. 6.43, diagonal M_A)."""
        a = self.M_A_diag
        S1 = skew(a[:3] * nu[:3])
        S2 = skew(a[3:] * nu[3:])
        C = np.zeros((6, 6))
        C[:3, 3:] = -S1
        C[3:, :3] = -S1
        C[3:, 3:] = -S2
        return C

    def mass_matrix(self, q):
        """M(q) (10,10), paper eq. (7), SPD."""
        return self._symmetric(pin.crba(self.pmodel, self.pdata, q))  # upper triangle, armature included

    def _symmetric(self, M_upper):
        """A copy of M_upper (10,10) with its strict lower triangle filled from the upper one."""
        M = M_upper.copy()
        Mf = M.reshape(-1)
        Mf[self._il_flat] = Mf[self._iu_flat]
        return M

    def coriolis_matrix(self, q, zeta):
        """C(q, zeta) (10,10) with c = C zeta at zero current: Pinocchio C_RB (M_dot - 2 C_RB skew)
        + C_A(nu)."""
        C = pin.computeCoriolisMatrix(self.pmodel, self.pdata, q, zeta).copy()
        C[:6, :6] += self.added_mass_coriolis_matrix(zeta[:6])
        return C

    def bias_rigid(self, q, zeta):
        """C_RB(q, zeta) zeta (10,) (rigid bodies incl. link added mass, no gravity)."""
        return pin.nonLinearEffects(self.pmodel, self.pdata, q, zeta).copy()

    def restoring_forces(self, q):
        """g(q) (10,): generalized weight + buoyancy (left-hand side of paper eq. (7))."""
        if not self.use_restoring:
            return np.zeros(self.nv)
        return pin.computeGeneralizedGravity(self.wmodel, self.wdata, q) + pin.computeGeneralizedGravity(
            self.bmodel, self.bdata, q
        )

    def _drag(self, zeta_rel):
        """D(q, zeta_rel) zeta_rel (10,); needs pdata joint Jacobians up to date (computeJointJacobians)."""
        if not self.damping:
            return np.zeros(self.nv)
        Jd = self._Jd
        md, dd, LOC = self.pmodel, self.pdata, self._LOCAL
        for rows, fid in self._cob_rows:
            Jd[rows] = pin.getFrameJacobian(md, dd, fid, LOC)
        v = Jd @ zeta_rel  # [link-COB twists relative to water, link axes (n x 6); nu_r (6)]
        # links: F = -0.5 rho Cd A |v| v  [Kol22]; vehicle: Fossen linear + quadratic, on nu_r
        return Jd.T @ ((self._drag_lin + self._drag_quad * np.abs(v)) * v)

    def terms(self, q, zeta, v_current_I=None, a_current_I=None) -> DynamicsTerms:
        """All terms of paper eq. (7) in one call (controllers at 100 Hz, plant at 1 kHz).

        v_current_I: (3,) m/s uniform current in {I} (a value, not a callable) or None.
        a_current_I: (3,) m/s^2, its time derivative at the same time, or None (default: the current-inertia
        term is not modelled, the previous model, bit-identical). Given, c includes -tau_c
        (current_inertia_force; zeros(3) = a steady current, whose body-frame twist still turns with the
        vehicle).
        """
        model, data = self.pmodel, self.pdata
        pin.computeAllTerms(model, data, q, zeta)  # M (upper), nle (= C_RB zeta, gravity 0), J, oMi
        M = self._symmetric(data.M)  # armature (= M_A) included
        zeta_rel = zeta if v_current_I is None else zeta - self._current_twist(q, v_current_I)
        nu_r = zeta_rel[:6]
        c = data.nle.copy()
        c[:6] += self._added_mass_coriolis(nu_r)  # Fossen relative-velocity form (README, derivation note D1)
        d = self._drag(zeta_rel)
        if a_current_I is not None:
            c -= self.current_inertia_force(q, zeta, v_current_I, a_current_I)
        g = self.restoring_forces(q)
        J = pin.getFrameJacobian(model, data, self.fid_tool, self._LWA)
        oMf = pin.updateFramePlacement(model, data, self.fid_tool)
        return DynamicsTerms(M=M, c=c, d=d, g=g, J=J, p_e_I=oMf.translation.copy(), R_IE=oMf.rotation.copy())

    def forward_dynamics(self, q, zeta, tau, lambda_I=None, v_current_I=None, a_current_I=None):
        """zeta_dot (10,) from M zeta_dot = tau - c - d - g - J^T lambda_I  (paper eq. (7), delta = 0);
        a_current_I as in terms()."""
        p_e_I, R_IE, J = self.kinematics(q)
        tau_eff = np.asarray(tau, float) - self.hydro_restoring(q, zeta, v_current_I, a_current_I)
        if lambda_I is not None:
            tau_eff -= J.T @ lambda_I
        return self.aba(q, zeta, tau_eff)

    # ---------------------------------------------------------------- fast path (plant)
    def kinematics(self, q):
        """One kinematics pass (joint Jacobians + placements stored in pdata): (p_e_I, R_IE, J).
        Must precede hydro_restoring() at the same q."""
        md, dd = self.pmodel, self.pdata
        pin.computeJointJacobians(md, dd, q)
        oMf = pin.updateFramePlacement(md, dd, self.fid_tool)
        J = pin.getFrameJacobian(md, dd, self.fid_tool, self._LWA)
        return oMf.translation.copy(), oMf.rotation.copy(), J

    def hydro_restoring(self, q, zeta, v_current_I, a_current_I=None):
        """C_A(nu_r) nu_r + D(q, zeta_rel) zeta_rel + g(q) [- tau_c(q, zeta, v_c, a_c) if a_current_I is
        given] (10,); uses pdata from kinematics(q)."""
        tau_c = None
        if a_current_I is not None:
            a3 = _floats3(a_current_I)
            v3 = None if v_current_I is None else _floats3(v_current_I)
            if not _any3(a3) and (v3 is None or not _any3(v3)):
                a_current_I = None  # no current at all: nothing to add (bitwise the former model)
        if a_current_I is not None:
            rows = _rot_T_rows(q)  # shared by zeta_c and tau_c
            vb = None
            zeta_rel = zeta
            z = zeta.tolist()
            if v3 is not None:
                vb = _mat3_vec(rows, v3)  # = _current_twist(q, v_c)[:3] bitwise
                # zeta_rel = zeta - _current_twist(q, v_c) (whose other entries are 0)
                zeta_rel = np.array([z[0] - vb[0], z[1] - vb[1], z[2] - vb[2], *z[3:]])
            tau_c = self._current_inertia(rows, q, z[3:6], vb, a3)
        else:
            zeta_rel = zeta - self._current_twist(q, v_current_I) if v_current_I is not None else zeta
        nu_r = zeta_rel[:6]
        h = self._drag(zeta_rel)
        h[:6] += self._added_mass_coriolis(nu_r)
        h += self.restoring_forces(q)
        if tau_c is not None:
            h -= tau_c
        return h

    def aba(self, q, zeta, tau_eff):
        """zeta_dot = M^-1 (tau_eff - C_RB zeta) by Pinocchio ABA (armature = vehicle added mass)."""
        return pin.aba(self.pmodel, self.adata, q, zeta, tau_eff)

    def kinetic_energy(self, q, zeta):
        """1/2 zeta^T M zeta, J."""
        return 0.5 * zeta @ self.mass_matrix(q) @ zeta

    def potential_energy(self, q):
        """Weight minus buoyancy potential, J (z down: U = -g . sum m p_cog + g . sum rho V p_cob)."""
        pin.forwardKinematics(self.pmodel, self.pdata, q)
        U = 0.0
        gz = self.params.environment.g
        geo = self.geometry
        T = self.pdata.oMi[1]
        for m, c in geo["weights"]:
            U -= m * gz * (T.act(np.asarray(c)))[2]
        for mb, c in geo["buoyancies"]:
            U += mb * gz * (T.act(np.asarray(c)))[2]
        for k in range(self.n_joints):
            T = self.pdata.oMi[k + 2]
            m, c = geo["link_mass_com"][k]
            U -= m * gz * T.act(c)[2]
            mb, cb = geo["link_buoy_cob"][k]
            U += mb * gz * T.act(cb)[2]
        return U
