"""The report of a headless run: its TimeSeries as the RunArrays a bag of the same run gives, judged by the
analysis of uvms_analysis (the same metrics, the same verdict, the same figures as `analyze`).

What the arrays hold (graph topic -> headless samples; stamps are sim time in integer ns from t = 0,
the scenario's time origin, as in the graph):
  /uvms/contact_true      every plant step (1 / physics_dt, 1 kHz): the true normal force f;
                          in_contact = f > 0 (the contact laws give f > 0 exactly when chi > 0)
  /uvms/controller_status every torque-layer cycle (controller_hz): e (the torque layer's errors),
                          e_lower / e_upper = bounds.M_lo / M_hi, b = barriers(e) (as dynamic_cbf_node),
                          b_k, b_d, b_v, xi, qp_ok, slack, residual, solve_time, inputs_ok
  /uvms/kinematic_status  every kinematic tick (kinematic_hz): e, bounds, b, b_scaled, b_k,
                          f_measured, f_desired
  /uvms/tau               every torque cycle: header stamp = the cycle time; source_stamp = the same
                          time (the F/T sensor is sampled at that tick)
Graph-only quantities a headless run does not have are None in its RunArrays and RunMeta, so null in
report.json: duration_wall_s (bag log time span), tau_rate_hz_wall / tau_period_ms_*_wall /
tau_max_gap_ms_wall (bag log times), e2e_latency_* (wrench -> tau over DDS), torque_compute_ms_* (the
graph's torque cycle), message_counts (no messages), bag (no bag), namespace (no graph).
"""

from __future__ import annotations

import numpy as np

from uvms_analysis.metrics import RunMeta
from uvms_analysis.report import compute_report
from uvms_analysis.run_arrays import (
    ContactSamples,
    ControllerSamples,
    KinematicSamples,
    RunArrays,
    TauSamples,
)
from uvms_analysis.run_params import RunParams
from uvms_cbf_control.errors import barriers
from uvms_cbf_control.status import INPUT_PROBLEMS
from uvms_scenario.scenario import Scenario

from .time_series import TimeSeries

GRAPH_ONLY_NOTE = (
    "headless run (no DDS, no bag): graph-only values are null: duration_wall_s, tau_*_wall, "
    "e2e_latency_*, torque_compute_ms_*, message_counts, bag, namespace"
)


def sim_ns(t_s) -> np.ndarray:
    """Sim seconds (k * physics_dt) -> integer ns, as the simulator stamps (step count * dt_ns)."""
    return np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)


def headless_arrays(ts: TimeSeries, scenario: Scenario) -> RunArrays:
    """The RunArrays of a headless run (module docstring); no log times, no wrench topic."""
    M_lo, M_hi = np.asarray(scenario.M_lo, float), np.asarray(scenario.M_hi, float)
    m, mk = len(ts.t), len(ts.kin_t)
    stamp = sim_ns(ts.t)
    e_cs = np.asarray(ts.e_ctrl, dtype=float).reshape(m, -1)
    f_phys = np.asarray(ts.f_phys, dtype=float)
    return RunArrays(
        contact=ContactSamples(stamp_ns=sim_ns(ts.t_phys), log_ns=None, f=f_phys, in_contact=f_phys > 0.0),
        controller=ControllerSamples(
            stamp_ns=stamp,
            log_ns=None,
            e=e_cs,
            e_lower=np.tile(M_lo, (m, 1)),
            e_upper=np.tile(M_hi, (m, 1)),
            b=barriers(e_cs, M_lo, M_hi),
            b_k=np.asarray(ts.b_k_ctrl, dtype=float),
            b_d=np.asarray(ts.b_d, dtype=float),
            b_v=np.asarray(ts.b_v, dtype=float),
            xi=np.asarray(ts.xi, dtype=float).reshape(m, -1),
            qp_ok=np.asarray(ts.qp_ok, dtype=bool),
            slack=np.asarray(ts.slack, dtype=float).reshape(m, -1),
            degraded_mode=np.asarray(ts.degraded, dtype=int),
            residual=np.asarray(ts.residual, dtype=float),
            solve_time=np.asarray(ts.solve_time_s, dtype=float),
            compute_time=None,  # the graph's torque cycle
            e2e_latency=None,  # wrench -> tau over DDS
            inputs_ok=np.array([s not in INPUT_PROBLEMS for s in ts.status], dtype=bool),
            uncertified=np.asarray(ts.uncertified, dtype=np.int64),
            status=np.asarray([int(v) for v in ts.status], dtype=np.int64),
        ),
        tau=TauSamples(
            stamp_ns=stamp,
            log_ns=None,
            source_ns=stamp.copy(),
            tau=np.asarray(ts.tau, dtype=float).reshape(m, -1),
        ),
        wrench=None,
        kinematic=KinematicSamples(
            stamp_ns=sim_ns(ts.kin_t),
            log_ns=None,
            e=np.asarray(ts.kin_e, dtype=float).reshape(mk, -1),
            e_lower=np.tile(M_lo, (mk, 1)),
            e_upper=np.tile(M_hi, (mk, 1)),
            b=np.asarray(ts.kin_b, dtype=float).reshape(mk, -1),
            b_scaled=np.asarray(ts.kin_b_scaled, dtype=float).reshape(mk, -1),
            b_k=np.asarray(ts.kin_b_k, dtype=float),
            f_measured=np.asarray(ts.kin_f_used, dtype=float),
            f_desired=np.asarray(ts.kin_f_d, dtype=float),
            uncertified=np.asarray(ts.kin_uncertified, dtype=np.int64),
        ),
    )


def headless_report(ts: TimeSeries, scenario: Scenario, warnings=()) -> tuple[RunArrays, RunParams, dict]:
    """(arrays, params, report) of a headless run: uvms_analysis.report.compute_report on its RunArrays."""
    arrays = headless_arrays(ts, scenario)
    params = RunParams.of(scenario)
    meta = RunMeta(
        bag_name=None,
        bag_path=None,
        duration_wall_s=None,
        namespace=None,
        message_counts=None,
        warnings=(GRAPH_ONLY_NOTE, *warnings),
    )
    return arrays, params, compute_report(arrays, params, meta)
