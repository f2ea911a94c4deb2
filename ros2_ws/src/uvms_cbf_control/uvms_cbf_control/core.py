"""The controller core: both CBF layers of one controller, behind the calls the nodes, the headless loop
and the offline regression make. Every control decision is taken here, from explicit arguments.

  kinematic_step(t, q, zeta, wrench_S, state_age_s)                            -> KinematicOutput
  torque_step(t, q, zeta, wrench_S, zeta_r, zeta_r_dot, state_age_s, reference_age_s, late) -> TorqueResult
  actuation_report(report_ns, command_ns, since_ns)  (the free-running graph: the plant's AppliedCommand)

Synchronous (the headless loop, the lockstep graph; the default) or asynchronous (the free-running
graph, derivation note D32): asynchronously the robust torque layer measures when its commands act from
the plant's reports and predicts the state at the application of each command.

Freshness (input ages in s of sim time, measured by the caller from the samples' stamps):
  * state_age_s > stale_timeout_s: STALE_STATE, the layer holds its previous output (the kinematic
    layer its last zeta_r with zeta_r_dot = 0, the torque layer its last accepted tau);
  * reference_age_s > stale_timeout_s + one kinematic period: STALE_REFERENCE, the torque layer tracks
    zeta_r = 0, zeta_r_dot = 0 (stop moving) and still enforces its CBF rows.
The measured wrench arrives in the sensor frame {S} and is turned into lambda_I (about the tool tip,
in {I}) here, so the nodes compute exactly what the headless loop computes.

The controller uses the NOMINAL model (plant.nominal_*), the estimate k_hat, and the current only if
dynamic.controller_knows_current; the plane and the reference come from the scenario's assembly.
"""

from __future__ import annotations

import numpy as np

from uvms_model.thrusters import ThrusterAllocation
from uvms_scenario.assembly import Assembly, current_model
from uvms_scenario.scenario import ContactWrenchMode, RowSet
from uvms_scenario.schema import N_DOF

from .dynamic_cbf import DynamicCBF, TorqueResult
from .finite import all_finite
from .kinematic_cbf import KinematicCBF, KinematicOutput
from .robust_design import robust_design
from .status import ControlStatus, Uncertified
from .switches import Switches

DEFAULT_STALE_TIMEOUT_S = 0.1


def lambda_I_from_sensor(wrench_S, R_IS, p_S_I, p_e_I):
    """lambda_I (6,) about the tool tip in {I} from wrench_S (6,) about the sensor origin in {S}.

    f_I = R_IS f_S;  m_e_I = R_IS m_S + (p_S_I - p_e_I) x f_I   (moment transport S -> E).
    """
    f_I = R_IS @ wrench_S[:3]
    m0, m1, m2 = (R_IS @ wrench_S[3:]).tolist()
    r0, r1, r2 = (p_S_I - p_e_I).tolist()
    f0, f1, f2 = f_I.tolist()
    # m_e_I = R_IS m_S + r x f_I with the cross product written out (3-vector numpy calls cost more)
    return np.array(
        [f0, f1, f2, m0 + (r1 * f2 - r2 * f1), m1 + (r2 * f0 - r0 * f2), m2 + (r0 * f1 - r1 * f0)]
    )


class ControllerCore:
    """Both controller layers for one controller instance. Methods are what the ROS nodes call."""

    def __init__(
        self,
        assembly: Assembly,
        switches: Switches = Switches(),
        stale_timeout_s: float = DEFAULT_STALE_TIMEOUT_S,
        asynchronous: bool = False,
    ):
        sc = assembly.scenario
        self.scenario = sc
        self.model = assembly.model_nominal
        self.plane = assembly.plane
        self.reference = assembly.reference
        self.contact_wrench = sc.dynamic.contact_wrench
        self.stale_timeout_s = float(stale_timeout_s)
        self.reference_timeout_s = self.stale_timeout_s + 1.0 / sc.rates.kinematic_hz
        dphi_bounds = (assembly.dphi_lo, assembly.dphi_hi)
        robust = robust_design(assembly) if sc.row_set is RowSet.ROBUST else None  # D28-D31
        self.kin = KinematicCBF(
            sc,
            self.model,
            self.plane,
            self.reference,
            dphi_bounds,
            cbf_enabled=switches.kinematic_cbf,
            force_estimate=None if robust is None or not sc.dynamic.robust.force_estimate else robust.force,
            robust_profile=robust is not None,
        )
        self.dyn = DynamicCBF(
            sc,
            self.model,
            self.plane,
            self.reference,
            assembly.delta_bar,
            dphi_bounds,
            thrusters=ThrusterAllocation(assembly.params_nominal),
            velocity_cbf=switches.velocity_cbf,
            energy_cbf=switches.energy_cbf,
            actuator_limits=switches.actuator_limits,
            current=current_model(sc),
            robust=robust,
            asynchronous=asynchronous,
        )
        self.switches = Switches(self.kin.cbf_enabled, self.dyn.vel_on, self.dyn.en_on, self.dyn.act)
        self._measured = (None, None)  # (input bytes, lambda_I) of the last measured_lambda_I

    def measured_lambda_I(self, q, wrench_S):
        """Full measured wrench at the tool tip in {I}. A pure function of (q, wrench_S); the last value is
        kept, since both layers ask for it with the same inputs when one core runs both (headless)."""
        q = np.asarray(q, float)
        wrench_S = np.asarray(wrench_S, float)
        key = q.tobytes() + wrench_S.tobytes()
        if key != self._measured[0]:
            p_e_I, _, p_S_I, R_IS = self.model.tool_and_sensor_pose(q)
            self._measured = (key, lambda_I_from_sensor(wrench_S, R_IS, p_S_I, p_e_I))
        return self._measured[1].copy()

    def lambda_I_used(self, q, wrench_S):
        """lambda_I the torque layer uses (dynamic.contact_wrench): NORMAL = f_meas n_s (frictionless
        plane model: measured tangential forces and moments are noise; a 6e-3 N m torque-noise fed
        forward into J^T lambda accelerates the wrist roll joint (6e-5 kg m^2) by ~100 rad/s^2), or FULL."""
        lam = self.measured_lambda_I(q, wrench_S)
        if self.contact_wrench is ContactWrenchMode.NORMAL:
            n = self.plane.n_s_I
            f_n = n @ lam[:3]
            lam = np.array([*(n * f_n).tolist(), 0.0, 0.0, 0.0])
        return lam

    def kinematic_step(self, t, q, zeta, wrench_S, state_age_s: float = 0.0) -> KinematicOutput:
        if not state_age_s <= self.stale_timeout_s:
            return self.kin.hold(t, ControlStatus.STALE_STATE)
        if not all_finite(q, wrench_S):
            return self.kin.hold(t, ControlStatus.NONFINITE_INPUT)
        lam_I = self.measured_lambda_I(q, wrench_S)
        f = float(self.plane.n_s_I @ lam_I[:3])
        return self.kin.step(t, q, zeta, f)

    def actuation_report(self, report_ns: int, command_ns: int | None, since_ns: int, held=False) -> None:
        """The plant at report_ns applies the command stamped command_ns (None: its safe command, or held:
        it holds its state) since since_ns (uvms_msgs/AppliedCommand); used by the asynchronous robust
        torque layer (D32)."""
        if self.dyn.timeline is not None:
            self.dyn.timeline.report(report_ns, command_ns, since_ns, held)

    def torque_step(
        self,
        t,
        q,
        zeta,
        wrench_S,
        zeta_r,
        zeta_r_dot,
        state_age_s: float = 0.0,
        reference_age_s: float = 0.0,
        late: bool = False,
    ) -> TorqueResult:
        if not state_age_s <= self.stale_timeout_s:
            return self.dyn.hold_at(t, ControlStatus.STALE_STATE, "held:stale_state")
        if not all_finite(q, wrench_S):
            return self.dyn.hold_at(t, ControlStatus.NONFINITE_INPUT, "rejected:nonfinite_input")
        reference_stale = not reference_age_s <= self.reference_timeout_s
        if reference_stale:
            zeta_r, zeta_r_dot = np.zeros(N_DOF), np.zeros(N_DOF)
        res = self.dyn.step(
            t, q, zeta, self.lambda_I_used(q, wrench_S), zeta_r, zeta_r_dot, state_age_s, late
        )
        if reference_stale and res.ok:
            res.status = ControlStatus.STALE_REFERENCE
            res.uncertified |= Uncertified.INPUTS
        return res
