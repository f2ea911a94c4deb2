"""Headless closed loop (no DDS) and the per-cycle ControllerCore the ROS nodes call.

Rates: plant at 1/physics_dt (1 kHz), kinematic layer at kinematic_hz, torque layer at controller_hz,
each output held (zero-order hold) until its next update. The F/T sensor is sampled when a controller
layer runs; the measured wrench arrives in {S} and is converted to lambda_I in the core
(ControllerCore.lambda_I_from_sensor), so the nodes compute exactly what this loop computes.

Plant/controller split (design.md section 1): the plant integrates the TRUE parameters
(plant.true_params_file + true_overrides, true stiffness contact.k, real current), the controller uses
the NOMINAL model (plant.nominal_params_file + nominal_overrides, k_hat, current unknown unless
dynamic.controller_knows_current).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .dynamic_cbf import DynamicCBF, TorqueResult
from .errors import Plane, barriers, cross3, soft_min_barrier, task_errors
from .kinematic_cbf import KinematicCBF, KinematicOutput
from .scenario import Scenario, check_initial_errors


# ---------------------------------------------------------------- frames
def lambda_I_from_sensor(wrench_S, R_IS, p_S_I, p_e_I):
    """lambda_I (6,) about the tool tip in {I} from wrench_S (6,) about the sensor origin in {S}.

    f_I = R_IS f_S;  m_e_I = R_IS m_S + (p_S_I - p_e_I) x f_I   (moment transport S -> E).
    """
    f_I = R_IS @ wrench_S[:3]
    m_I = R_IS @ wrench_S[3:] + cross3(p_S_I - p_e_I, f_I)
    return np.concatenate([f_I, m_I])


def sensor_from_lambda_I(lambda_I, R_IS, p_S_I, p_e_I):
    """Inverse of lambda_I_from_sensor (used only when the model has no wrench_in_sensor)."""
    f_I = lambda_I[:3]
    m_S_I = lambda_I[3:] - np.cross(p_S_I - p_e_I, f_I)
    return np.concatenate([R_IS.T @ f_I, R_IS.T @ m_S_I])


class ControllerCore:
    """Both controller layers for one controller instance. Methods are what the ROS nodes call."""

    def __init__(self, scenario: Scenario, model, thrusters=None, switches: dict | None = None, current=None):
        sw = dict(switches or {})
        self.sc = scenario
        self.model = model
        self.plane = scenario.plane
        self.kin = KinematicCBF(scenario, model, self.plane, cbf_enabled=sw.get("kinematic_cbf"))
        self.dyn = DynamicCBF(scenario, model, self.plane, thrusters=thrusters,
                              velocity_cbf=sw.get("velocity_cbf"), energy_cbf=sw.get("energy_cbf"),
                              actuator_limits=sw.get("actuator_limits"), current=current)
        self.last_kin: KinematicOutput | None = None

    def lambda_I_from_sensor(self, q, wrench_S):
        """Full measured wrench at the tool tip in {I}."""
        p_e_I, _ = self.model.forward_kinematics(q)
        if hasattr(self.model, "sensor_pose"):
            p_S_I, R_IS = self.model.sensor_pose(q)
        else:  # sensor at the tool tip, axes of {E}
            p_S_I, R_IS = self.model.forward_kinematics(q)
        return lambda_I_from_sensor(np.asarray(wrench_S, float), R_IS, p_S_I, p_e_I)

    def lambda_I_used(self, q, wrench_S):
        """lambda_I the controller uses (dynamic.contact_wrench): 'normal' = f_meas n_s (frictionless plane
        model: measured tangential forces and moments are noise; a 6e-3 N m torque-noise fed forward into
        J^T lambda accelerates the wrist roll joint (6e-5 kg m^2) by ~100 rad/s^2), or 'full'."""
        lam = self.lambda_I_from_sensor(q, wrench_S)
        if self.sc.dyn["contact_wrench"] == "normal":
            n = self.plane.n_s_I
            lam = np.concatenate([n * (n @ lam[:3]), np.zeros(3)])
        return lam

    def kinematic_step(self, t, q, zeta, wrench_S) -> KinematicOutput:
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(wrench_S))):
            out = self.kin.step(t, q, zeta, float("nan"))  # flagged hold, never raises
        else:
            lam_I = self.lambda_I_from_sensor(q, wrench_S)
            f = float(self.plane.n_s_I @ lam_I[:3])
            out = self.kin.step(t, q, zeta, f)
        self.last_kin = out
        return out

    def torque_step(self, t, q, zeta, wrench_S, kin: KinematicOutput | None = None) -> TorqueResult:
        kin = kin if kin is not None else self.last_kin
        if np.all(np.isfinite(q)) and np.all(np.isfinite(wrench_S)):
            lam_I = self.lambda_I_used(q, wrench_S)
        else:
            lam_I = np.full(6, np.nan)
        return self.dyn.step(t, q, zeta, lam_I, kin)


# ---------------------------------------------------------------- building the system
def _params(file_key, overrides):
    from uvms_model import params as P  # noqa: PLC0415
    if file_key in (None, "default"):
        path = P.default_params_path()
    elif file_key == "perturbed":
        path = P.perturbed_params_path()
    else:
        path = file_key
    return P.load_model_params(path, overrides=overrides or None)


def resolve_plane(scenario: Scenario, model) -> Plane:
    pl = scenario.contact["plane"]
    if isinstance(pl["p_s_I"], str):
        if pl["p_s_I"] != "auto":
            raise ValueError("contact.plane.p_s_I must be a list or 'auto'")
        p_s_I, _ = model.forward_kinematics(np.array(scenario.raw["plant"]["q_guess"], float))
    else:
        p_s_I = np.array(pl["p_s_I"], float)
    scenario.plane = Plane(p_s_I, pl["n_s_I"], pl["t1_I"], pl["t2_I"])
    return scenario.plane


@dataclass
class System:
    scenario: Scenario
    model_nominal: object
    model_true: object
    contact: object
    thrusters: object
    plant: object
    core: ControllerCore
    q0: np.ndarray
    e0: np.ndarray


def build_system(scenario: Scenario, switches=None) -> System:
    from uvms_model.contact import ContactModel  # noqa: PLC0415
    from uvms_model.initial import solve_initial_contact  # noqa: PLC0415
    from uvms_model.model import UVMSModel  # noqa: PLC0415
    from uvms_model.plant import Plant  # noqa: PLC0415
    from uvms_model.thrusters import ThrusterAllocation  # noqa: PLC0415

    pr = scenario.raw["plant"]
    p_nom = _params(pr["nominal_params_file"], pr["nominal_overrides"])
    p_true = _params(pr["true_params_file"], pr["true_overrides"])
    m_nom, m_true = UVMSModel(p_nom), UVMSModel(p_true)
    plane = resolve_plane(scenario, m_nom)
    c = scenario.contact
    contact = ContactModel(plane.p_s_I, plane.n_s_I, c["law"], c["k"], friction=c["friction"])
    q0 = solve_initial_contact(m_true, contact, scenario.f0, scenario.R_d_IE,
                               np.array(pr["q_guess"], float))
    p_e0, R0 = m_true.forward_kinematics(q0)
    scenario.p_t0 = plane.tangential(p_e0)
    f0 = contact.force(contact.deformation(p_e0))
    f_d, _, p_d, _, R_d, _ = scenario.reference(0.0)
    e0 = task_errors(f0, p_e0, R0, f_d, p_d, R_d, plane)
    check_initial_errors(scenario, e0)          # paper eq. eq:11 at t = 0
    thr = ThrusterAllocation(p_true)             # same geometry; limits from the plant file
    plant = Plant(m_true, contact, scenario.current, dt=scenario.rates["physics_dt"], q0=q0,
                  zeta0=np.zeros(10))
    thr_nom = ThrusterAllocation(p_nom)
    core = ControllerCore(scenario, m_nom, thrusters=thr_nom, switches=switches, current=scenario.current)
    return System(scenario, m_nom, m_true, contact, thr, plant, core, q0, e0)


# ---------------------------------------------------------------- sensor
class FTSensorNoise:  # noqa: D101 - kept: wraps uvms_model.sensor.FTSensor (the ONE noise model)
    """F/T noise through uvms_model.sensor.FTSensor (std = noise_rel * f_d on forces, * lever on torques,
    i.e. 5 % of the desired force as in the paper), plus an optional absolute std noise_abs. Seeded."""

    def __init__(self, noise_rel, noise_abs, seed, force_scale=1.0):
        from uvms_model.sensor import FTSensor  # noqa: PLC0415
        self.sensor = FTSensor(noise_ratio=float(noise_rel), force_scale=float(force_scale))
        self.abs = float(noise_abs)
        self.rng = np.random.default_rng(seed)

    def __call__(self, wrench_S):
        w = self.sensor.measure(wrench_S, self.rng)
        if self.abs > 0:
            w = w + self.abs * self.rng.standard_normal(6)
        return w


def scenario_sensor(scenario: Scenario, noise_rel=None, noise_abs=None, seed=None) -> FTSensorNoise:
    """The F/T sensor of a scenario (headless loop and simulator node alike); None keeps its value."""
    s = scenario.raw["sensor"]
    return FTSensorNoise(s["noise_rel"] if noise_rel is None else noise_rel,
                         s["noise_abs"] if noise_abs is None else noise_abs,
                         scenario.raw["seed"] if seed is None else seed, force_scale=scenario.f_d)


def _true_wrench_S(system: System, q, lambda_I):
    m, contact = system.model_true, system.contact
    p_e_I, R_IE = m.forward_kinematics(q)
    if hasattr(m, "sensor_pose"):
        p_S_I, R_IS = m.sensor_pose(q)
    else:
        p_S_I, R_IS = p_e_I, R_IE
    if hasattr(contact, "wrench_in_sensor"):
        return np.asarray(contact.wrench_in_sensor(lambda_I, p_e_I, R_IS, p_S_I), float)
    return sensor_from_lambda_I(lambda_I, R_IS, p_S_I, p_e_I)


def true_wrench_in_sensor(system: System, q, lambda_I):
    """Public name of _true_wrench_S: TRUE contact wrench lambda_I (about the tip, {I}) expressed in {S}."""
    return _true_wrench_S(system, q, lambda_I)


# ---------------------------------------------------------------- time series
@dataclass
class TimeSeries:
    """Controller-rate samples (100 Hz) plus plant-rate force (t_phys, f_phys)."""
    t: np.ndarray
    f_true: np.ndarray
    f_meas: np.ndarray
    e: np.ndarray            # controller's errors (measured force)
    e_true: np.ndarray       # true errors (true force)
    e_lo: np.ndarray
    e_hi: np.ndarray
    b_i: np.ndarray          # barriers of the TRUE errors
    b_k: np.ndarray          # soft-min of true scaled barriers
    b_k_ctrl: np.ndarray     # soft-min the controller used
    b_d: np.ndarray
    b_v: np.ndarray
    xi: np.ndarray
    tau: np.ndarray
    tau_des: np.ndarray
    zeta: np.ndarray
    zeta_r: np.ndarray
    zeta_r_dot: np.ndarray
    slack: np.ndarray
    qp_ok: np.ndarray
    qp_status: list
    iterations: np.ndarray
    solve_time_s: np.ndarray     # QP only: OSQP update + solve (+ tight re-solve) + row checks
    step_time_s: np.ndarray      # whole torque step (DynamicCBF.step)
    resolved: np.ndarray         # tight re-solve was needed
    residual: np.ndarray
    kin_residual: np.ndarray
    kin_active: np.ndarray
    t_phys: np.ndarray
    f_phys: np.ndarray
    q0: np.ndarray = field(default_factory=lambda: np.zeros(11))

    def summary(self) -> dict:
        ratio = np.where(self.e_true >= 0, self.e_true / self.e_hi, self.e_true / self.e_lo)  # e_lo = -Mlo
        return dict(f_min=float(self.f_phys.min()), f_max=float(self.f_phys.max()),
                    max_error_ratio=float(np.max(ratio)), min_b_i=float(self.b_i.min()),
                    min_b_k=float(self.b_k.min()), min_b_d=float(np.nanmin(self.b_d)),
                    min_b_v=float(np.nanmin(self.b_v)), max_abs_xi=float(np.nanmax(np.abs(self.xi))),
                    max_slack=float(np.nanmax(self.slack)), n_not_ok=int(np.sum(~self.qp_ok)),
                    max_residual=float(np.nanmax(self.residual)),
                    max_kin_residual=float(np.max(self.kin_residual)),
                    solve_time_p50_us=float(np.median(self.solve_time_s) * 1e6),
                    solve_time_p99_us=float(np.percentile(self.solve_time_s, 99) * 1e6),
                    step_time_p50_us=float(np.median(self.step_time_s) * 1e6),
                    step_time_p99_us=float(np.percentile(self.step_time_s, 99) * 1e6),
                    n_resolved=int(np.sum(self.resolved)))


def run_headless(scenario: Scenario, duration=None, switches=None, system: System | None = None) -> TimeSeries:
    """Run the closed loop without DDS; returns a TimeSeries. switches: {'kinematic_cbf','velocity_cbf',
    'energy_cbf','actuator_limits'} -> bool (None entries keep the scenario's value)."""
    sysm = system or build_system(scenario, switches)
    sc, plant, core = sysm.scenario, sysm.plant, sysm.core
    dt = sc.rates["physics_dt"]
    T = sc.duration if duration is None else float(duration)
    n = int(round(T / dt))
    r_c = int(round(1.0 / (sc.rates["controller_hz"] * dt)))
    r_k = int(round(1.0 / (sc.rates["kinematic_hz"] * dt)))
    sensor = scenario_sensor(sc)
    M_lo, M_hi = sc.M_lo, sc.M_hi
    eta = core.dyn.eta
    rows = {k: [] for k in ("t", "f_true", "f_meas", "e", "e_true", "b_i", "b_k", "b_k_ctrl", "b_d", "b_v", "xi",
                            "tau", "tau_des", "zeta", "zeta_r", "zeta_r_dot", "slack", "qp_ok", "qp_status",
                            "iterations", "solve_time_s", "step_time_s", "resolved", "residual", "kin_residual", "kin_active")}
    f_phys = np.empty(n + 1)
    tau = np.zeros(10)
    kin = None
    wrench_meas = None
    for k in range(n + 1):
        t = k * dt
        q, zeta = plant.q.copy(), plant.zeta.copy()
        lam_true = np.asarray(plant.lambda_I, float)
        f_phys[k] = float(plant.f)
        if k == n:
            break
        if k % r_k == 0 or k % r_c == 0:
            wrench_meas = sensor(_true_wrench_S(sysm, q, lam_true))
        if k % r_k == 0:
            kin = core.kinematic_step(t, q, zeta, wrench_meas)
        if k % r_c == 0:
            res = core.torque_step(t, q, zeta, wrench_meas, kin)
            tau = res.tau
            p_e_I, R_IE = sysm.model_true.forward_kinematics(q)
            f_d, _, p_d, _, R_d, _ = sc.reference(t)
            e_true = task_errors(float(plant.f), p_e_I, R_IE, f_d, p_d, R_d, sc.plane)
            bk_true, _ = soft_min_barrier(e_true, M_lo, M_hi, eta)
            rows["t"].append(t); rows["f_true"].append(float(plant.f))
            rows["f_meas"].append(kin.f_used); rows["e"].append(kin.e); rows["e_true"].append(e_true)
            rows["b_i"].append(barriers(e_true, M_lo, M_hi)); rows["b_k"].append(bk_true)
            rows["b_k_ctrl"].append(res.b_k); rows["b_d"].append(res.b_d); rows["b_v"].append(res.b_v)
            rows["xi"].append(res.xi); rows["tau"].append(res.tau); rows["tau_des"].append(res.tau_des)
            rows["zeta"].append(zeta); rows["zeta_r"].append(kin.zeta_r); rows["zeta_r_dot"].append(kin.zeta_r_dot)
            rows["slack"].append(res.slack); rows["qp_ok"].append(res.ok); rows["qp_status"].append(res.status)
            rows["iterations"].append(res.iterations); rows["solve_time_s"].append(res.solve_time_s)
            rows["step_time_s"].append(res.step_time_s); rows["resolved"].append(res.resolved)
            rows["residual"].append(res.residual); rows["kin_residual"].append(kin.residual)
            rows["kin_active"].append(kin.active)
        plant.step(tau)
        if not np.all(np.isfinite(plant.q)):
            break
    arr = {k: (v if k == "qp_status" else np.array(v)) for k, v in rows.items()}
    m = len(arr["t"])
    return TimeSeries(e_lo=np.tile(-M_lo, (m, 1)), e_hi=np.tile(M_hi, (m, 1)),
                      t_phys=np.arange(len(f_phys[:k + 1])) * dt, f_phys=f_phys[:k + 1], q0=sysm.q0, **arr)
