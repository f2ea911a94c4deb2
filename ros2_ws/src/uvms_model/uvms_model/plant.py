"""Fixed-step UVMS plant: paper eq. (7) with compliant contact and sea current, zero-order-hold tau.

Integrators (see README for the measured cost):
  'euler_si' (default): semi-implicit (symplectic) Lie-group Euler, ONE dynamics evaluation per step:
        zeta_{k+1} = zeta_k + dt * FD(q_k, zeta_k, tau, lambda(q_k, zeta_k), v_c(t_k))
        q_{k+1}    = q_k (+) dt * zeta_{k+1}   (exponential map on SE(3) x R^n)
  'rk4': classical RK4 on the Lie group (stage configurations by the exponential map, increments combined in
        the tangent space of q_k), four evaluations per step, for accuracy checks.
Every evaluation at time t (the step time, or the RK4 stage time) uses v_c = current(t), a_c =
current.acceleration(t) (the added mass on the relative acceleration, model.current_inertia_force) and the
contact stiffness at t (ContactModel.k_schedule). `current` is a current object of uvms_model.current, or
any callable t -> (3,) (wrapped once, at construction, in FunctionCurrent: finite-difference acceleration).
"""

from __future__ import annotations

import numpy as np

from .current import as_current


class Plant:
    def __init__(
        self,
        model,
        contact=None,
        current=None,
        dt: float = 1e-3,
        q0=None,
        zeta0=None,
        method: str = "euler_si",
        t0: float = 0.0,
        actuation=None,
    ):
        if dt <= 0.0:
            raise ValueError("dt must be > 0")
        if method not in ("euler_si", "rk4"):
            raise ValueError(f"method must be euler_si or rk4, got {method!r}")
        self.model = model.fork()  # private Pinocchio data: the cached kinematics below stay valid
        self.contact = contact
        self.current = as_current(current)  # None -> no_current; has .acceleration(t)
        self.dt = float(dt)
        self.method = method
        # the actuators between the command and the plant (uvms_model.actuation), None: tau acts as given
        self.actuation = actuation
        self.saturated_steps = 0  # physics steps whose command the actuators could not deliver
        self.q = model.neutral() if q0 is None else np.array(q0, dtype=float)
        self.q[3:7] /= np.linalg.norm(self.q[3:7])
        self.zeta = np.zeros(model.nv) if zeta0 is None else np.array(zeta0, dtype=float)
        self.t = float(t0)
        self.lambda_I = np.zeros(6)
        self.f = 0.0
        self.p_e_I = np.zeros(3)
        self.R_IE = np.eye(3)
        self._update_contact_state()

    def _accel(self, q, zeta, tau, t, kin=None):
        """zeta_dot at (q, zeta, t) (paper eq. (7), delta = 0): ABA on tau - c_A - d - g - J^T lambda.

        kin = (p_e_I, R_IE, J, lambda_I, f) already evaluated at q, zeta, t (pdata valid), or None."""
        m = self.model
        if kin is None:
            p, R, J = m.kinematics(q)
            lam, f = self._contact_wrench(p, J, zeta, t)
        else:
            p, R, J, lam, f = kin
        cur = self.current
        tau_eff = tau - m.hydro_restoring(q, zeta, cur(t), cur.acceleration(t))
        if f != 0.0:  # lambda_I = 0 without contact force
            tau_eff -= lam @ J  # J^T lambda
        return m.aba(q, zeta, tau_eff), lam

    def _update_contact_state(self):
        """Kinematics and contact wrench at the current state and time t; cached for the next step."""
        p, R, J = self.model.kinematics(self.q)
        self.p_e_I, self.R_IE = p, R
        if self.contact is not None:
            self.lambda_I, self.f = self._contact_wrench(p, J, self.zeta, self.t)  # f = Phi(chi)
        self._kin = (p, R, J, self.lambda_I if self.contact is not None else None, self.f)

    def _contact_wrench(self, p, J, zeta, t):
        """(contact wrench lambda_I, normal force f) at tool position p (Jacobian J, velocity zeta) and
        time t, or (None, 0.0) without a contact model."""
        c = self.contact
        if c is None:
            return None, 0.0
        return c.wrench_and_force(p, J @ zeta if c.uses_velocity else None, t)  # v_e_I: friction only

    def hold(self):
        """Advance time by one dt without integrating: the plant is held (e.g. by a launch cradle
        until its controller starts); q and zeta are unchanged, the contact wrench is re-evaluated at the new
        time (it changes only if the wall's stiffness is scheduled to change, ContactModel.k_schedule)."""
        self.t += self.dt
        if self.contact is not None and self.contact.k_schedule:
            self._update_contact_state()

    def step(self, tau):
        """Advance one dt with tau (nv,) held constant. After the call, q, zeta, t, and lambda_I / f
        (contact wrench / true normal force) refer to the new state at time t."""
        tau = np.asarray(tau, dtype=float)
        if self.actuation is not None:
            tau, saturated = self.actuation(tau)
            self.saturated_steps += saturated
        dt = self.dt
        m = self.model
        if self.method == "euler_si":
            a, _ = self._accel(self.q, self.zeta, tau, self.t, self._kin)
            self.zeta = self.zeta + dt * a
            self.q = m.integrate_configuration(self.q, self.zeta, dt)
        else:
            q0, z0, t0 = self.q, self.zeta, self.t
            a1, _ = self._accel(q0, z0, tau, t0, self._kin)
            k1q, k1z = z0, a1
            q2 = m.integrate_configuration(q0, 0.5 * dt * k1q, 1.0)
            z2 = z0 + 0.5 * dt * k1z
            a2, _ = self._accel(q2, z2, tau, t0 + 0.5 * dt)
            q3 = m.integrate_configuration(q0, 0.5 * dt * z2, 1.0)
            z3 = z0 + 0.5 * dt * a2
            a3, _ = self._accel(q3, z3, tau, t0 + 0.5 * dt)
            q4 = m.integrate_configuration(q0, dt * z3, 1.0)
            z4 = z0 + dt * a3
            a4, _ = self._accel(q4, z4, tau, t0 + dt)
            self.zeta = z0 + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
            self.q = m.integrate_configuration(q0, (k1q + 2 * z2 + 2 * z3 + z4) / 6.0, dt)
        self.t += dt
        self._update_contact_state()
