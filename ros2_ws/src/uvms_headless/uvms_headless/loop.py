"""The closed loop without DDS: the true plant and F/T sensor (uvms_scenario.assembly) and the
controller core (uvms_cbf_control.core), stepped exactly as the node graph steps them.

Rates: plant at 1/physics_dt (1 kHz), kinematic layer at kinematic_hz, torque layer at controller_hz,
each output held (zero-order hold) until its next update. The F/T sensor is sampled when a controller
layer runs; the measured wrench arrives in {S} and is converted to lambda_I in the core, so the nodes
compute exactly what this loop computes. Inputs are always fresh here (ages 0).
"""

from __future__ import annotations

import collections
import math

import numpy as np

from uvms_cbf_control.core import ControllerCore
from uvms_cbf_control.errors import SoftMinBarrier, barriers
from uvms_cbf_control.switches import Switches
from uvms_model.sensor import true_wrench_in_sensor
from uvms_scenario.assembly import Assembly, assemble, build_plant, build_sensor
from uvms_scenario.scenario import Scenario
from uvms_scenario.schema import N_DOF
from uvms_scenario.task import task_errors

from .time_series import TimeSeries

ROW_KEYS = (
    "t",
    "f_true",
    "f_meas",
    "e",
    "e_true",
    "e_ctrl",
    "status",
    "b_i",
    "b_k",
    "b_k_ctrl",
    "b_d",
    "b_v",
    "xi",
    "tau",
    "tau_des",
    "q",
    "zeta",
    "zeta_r",
    "zeta_r_dot",
    "slack",
    "qp_ok",
    "qp_status",
    "iterations",
    "solve_time_s",
    "step_time_s",
    "resolved",
    "residual",
    "kin_residual",
    "kin_active",
    "degraded",
    "uncertified",
    "force_bound",
)


# ROW_KEYS as the loop records them, one tuple per controller tick (e_true, b_i, b_k: after the loop).
LOOP_ROW_KEYS = tuple(k for k in ROW_KEYS if k not in ("e_true", "b_i", "b_k"))

# What the kinematic layer published at each of its ticks (KinematicStatus in the graph).
KIN_ROW_KEYS = (
    "kin_t",
    "kin_e",
    "kin_b",
    "kin_b_scaled",
    "kin_b_k",
    "kin_f_used",
    "kin_f_d",
    "kin_status",
    "kin_uncertified",
)


def run_headless(
    scenario: Scenario,
    duration=None,
    switches=None,
    assembly: Assembly | None = None,
    progress=None,
    progress_every: int = 1000,
    actuation_delay_s: float = 0.0,
    actuation_jitter_s: float = 0.0,
) -> TimeSeries:
    """Run the closed loop without DDS; returns a TimeSeries. switches: a uvms_cbf_control.switches.Switches
    or a mapping {'kinematic_cbf', 'velocity_cbf', 'energy_cbf', 'actuator_limits'} -> bool (missing or
    None entries keep the scenario's value).

    progress: optional callable progress(t, t_end) (sim seconds), called every progress_every plant
    steps (before the step at t); it only observes, the loop's numbers do not depend on it.

    actuation_delay_s, actuation_jitter_s: the command computed for the state of time t acts from t + d
    until the next one acts, d = actuation_delay_s + a uniform draw in [0, actuation_jitter_s] per command
    (seeded from the scenario's seed; rounded to physics steps; a command never overtakes the one before),
    as in the free-running graph where the state's age, the cycle and the transport delay it. Then the
    controller runs asynchronously and gets the plant's reports of what acts since when, as the
    simulator node publishes them (uvms_msgs/AppliedCommand, derivation note D32). Both 0: the
    synchronous loop."""
    asm = assembly or assemble(scenario)
    sc = asm.scenario
    sw = switches if isinstance(switches, Switches) else Switches.of(switches)
    dt = sc.rates.physics_dt
    n_delay = int(round(float(actuation_delay_s) / dt))
    n_jitter = int(round(float(actuation_jitter_s) / dt))
    asynchronous = n_delay > 0 or n_jitter > 0
    core = ControllerCore(asm, sw, asynchronous=asynchronous)
    plant = build_plant(asm)
    sensor = build_sensor(sc)
    T = sc.duration if duration is None else float(duration)
    n = int(round(T / dt))
    r_c = int(round(1.0 / (sc.rates.controller_hz * dt)))
    r_k = int(round(1.0 / (sc.rates.kinematic_hz * dt)))
    M_lo, M_hi = sc.M_lo, sc.M_hi
    eta = core.dyn.eta
    # one tuple per tick (LOOP_ROW_KEYS / KIN_ROW_KEYS order), columns made after the loop
    rows, kin_rows = [], []
    true_pose = []  # (t, f, p_e_I, R_IE) of the plant at each controller tick: true errors after the loop
    every = max(1, int(progress_every))
    f_phys = []
    tau = np.zeros(N_DOF)
    dt_ns = int(round(dt * 1e9))
    jitter = np.random.default_rng([int(sc.seed), 1])  # the delays' draws (the sensor has its own stream)
    issued = collections.deque()  # delayed commands: (first plant step they act at, stamp ns, tau)
    # (stamp ns of the command acting, None: none yet, the plant is held as the simulator node holds it
    # until its first tau; since ns)
    acting = (None, 0)
    last_start = 0
    kin = None
    wrench_meas = None
    k = 0
    for k in range(n + 1):
        f_phys.append(plant.f)
        if k == n:
            break
        if progress is not None and k % every == 0:
            progress(k * dt, n * dt)
        kin_tick, ctrl_tick = k % r_k == 0, k % r_c == 0
        if kin_tick or ctrl_tick:  # the state the controller layers see (copies: the plant steps on)
            t = k * dt
            q, zeta = plant.q.copy(), plant.zeta.copy()
            lam_true = np.asarray(plant.lambda_I, float)
            wrench_meas = sensor(true_wrench_in_sensor(asm.model_true, asm.contact, q, lam_true))
        if kin_tick:
            kin = core.kinematic_step(t, q, zeta, wrench_meas)
            kin_rows.append(
                (
                    t,
                    kin.e,
                    kin.b,
                    kin.b_scaled,
                    kin.b_k,
                    kin.f_used,
                    kin.f_d,
                    kin.status,
                    int(kin.uncertified),
                )
            )
        if ctrl_tick:
            if asynchronous:
                core.actuation_report(k * dt_ns, acting[0], acting[1], held=acting[0] is None)
            res = core.torque_step(t, q, zeta, wrench_meas, kin.zeta_r, kin.zeta_r_dot)
            if asynchronous:
                d = n_delay + (int(jitter.integers(0, n_jitter + 1)) if n_jitter else 0)
                last_start = max(last_start, k + d)
                issued.append((last_start, k * dt_ns, res.tau))
            else:
                tau = res.tau
            true_pose.append((t, float(plant.f), plant.p_e_I, plant.R_IE))  # the plant's pose at q
            rows.append(
                (
                    t,
                    float(plant.f),
                    kin.f_used,
                    kin.e,
                    res.e,
                    res.status,
                    res.b_k,
                    res.b_d,
                    res.b_v,
                    res.xi,
                    res.tau,
                    res.tau_des,
                    q,
                    zeta,
                    kin.zeta_r,
                    kin.zeta_r_dot,
                    res.slack,
                    res.ok,
                    res.qp_status,
                    res.iterations,
                    res.solve_time_s,
                    res.step_time_s,
                    res.resolved,
                    res.residual,
                    kin.residual,
                    kin.active,
                    int(res.degraded),
                    int(res.uncertified),
                    res.force_bound,
                )
            )
        while issued and issued[0][0] <= k:
            start, stamp, tau = issued.popleft()
            acting = (stamp, start * dt_ns)
        if asynchronous and acting[0] is None:
            plant.hold()
        else:
            plant.step(tau)
        if not all(map(math.isfinite, plant.q.tolist())):
            break
    cols = _columns(LOOP_ROW_KEYS, rows)
    soft_min = SoftMinBarrier(M_lo, M_hi, eta)
    e_true, b_i, b_k = [], [], []
    for t, f, p_e_I, R_IE in true_pose:  # the true errors (true force and pose) at the controller ticks
        f_d, _, p_d, _, R_d, _ = asm.reference.at(t)
        e = task_errors(f, p_e_I, R_IE, f_d, p_d, R_d, asm.plane)
        e_true.append(e)
        b_i.append(barriers(e, M_lo, M_hi))
        b_k.append(soft_min(e)[0])
    cols.update(e_true=e_true, b_i=b_i, b_k=b_k)
    arr = {key: (cols[key] if key in ("qp_status", "status") else np.array(cols[key])) for key in ROW_KEYS}
    kin_cols = _columns(KIN_ROW_KEYS, kin_rows)
    arr.update({key: (v if key == "kin_status" else np.array(v)) for key, v in kin_cols.items()})
    m = len(arr["t"])
    return TimeSeries(
        e_lo=np.tile(-M_lo, (m, 1)),
        e_hi=np.tile(M_hi, (m, 1)),
        t_phys=np.arange(k + 1) * dt,
        f_phys=np.array(f_phys),
        q0=np.array(asm.q0),
        **arr,
    )


def _columns(keys, rows) -> dict:
    """{key: list of that field over the rows} for rows of tuples in keys order."""
    cols = list(zip(*rows)) if rows else [() for _ in keys]
    return {key: list(col) for key, col in zip(keys, cols, strict=True)}
