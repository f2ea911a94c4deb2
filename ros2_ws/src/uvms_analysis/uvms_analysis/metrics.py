"""The metrics of one run (report.json's values; the verdict is uvms_analysis.verdict): one function per
concern, composed by compute_metrics. Pure: RunArrays, RunParams and the run's RunMeta in, a dict out.

Definitions (all computed from the run's arrays; no control math beyond these):
  duration_s        sim-time span (header stamps) of /uvms/contact_true, /uvms/controller_status, /uvms/tau;
                    duration_wall_s is the bag log-time span.
  force_min_N/max_N ground-truth normal force f of /uvms/contact_true.
  contact_lost      true if any /uvms/contact_true sample has in_contact false.
  k_outside_range   true when the scenario's true stiffness (contact.k or a scheduled k) lies outside
                    contact.k_range (null without a valid scenario); a warning says so.
  f_d_N             desired force f_d(t) at the scenario's t = 0; f_d_min_N / f_d_max_N: its range over
                    the /uvms/contact_true sample times. f_d(t) is uvms_scenario.reference.desired_force of
                    the run's scenario (RunParams); without a valid scenario f_d is unknown (null) and the e_f
                    ratio falls back to the statuses' e.
  max_error_ratio   max over coordinates i and samples of e_i / e_upper_i (e_i >= 0) or -e_i / e_lower_i
                    (e_i < 0), with -e_lower < e < e_upper the bounds carried by the status messages
                    (primary source; where a status bound is not > 0 the scenario's bounds.M_lo / M_hi).
                    e_f = f_true - f_d(t) at each /uvms/contact_true sample (the statuses' e_f carries the
                    F/T noise; that view is max_error_ratio_measured); e_y .. e_o3 from
                    /uvms/controller_status and, when recorded, /uvms/kinematic_status (computed from the
                    noise-free state). < 1 means strictly inside.
  max_xi            max |xi_i| of /uvms/controller_status (normalised velocity error, < 1 inside).
  min_barrier       smallest raw b_i = (e_i + e_lower_i)(e_upper_i - e_i) (paper eq. (15)) on the errors
                    max_error_ratio judges (e_f from the true force, e_y .. e_o3 from the statuses);
                    min_barrier_measured: the same from the statuses alone (the controller's noisy e_f).
  qp_solves         number of /uvms/controller_status cycles; qp_infeasible: cycles with qp_ok false
                    other than the DELAYED ones (their QP was not attempted: the damping fallback).
  delayed_cycles    torque cycles with status DELAYED (the free-running graph beyond the design's
                    max_delay, or a missed deadline: the damping fallback, derivation note D32);
                    delayed_fraction: of all cycles.
  actuation_delay_ms_*  from /uvms/applied_command (recorded free-running runs): for every tau that acted,
                    acting_since - its header stamp; commands_not_applied: tau messages that never acted
                    (the next arrived within the same plant tick); late_applications: commands that
                    started later than their cycle's lead_hi assumed (lead from the state's time);
                    late_unflagged: those not followed by a cycle flagged DELAY (after their own cycle,
                    within LATE_FLAG_CYCLES cycles of their start): a defect of the certificate, 0
                    expected. Null without the topic.
  slack_max         largest |slack| of any CBF row in any cycle (0 when no slack was used).
  degraded_s        slack_cycles (cycles with a relaxed CBF row) x the median tau period: sim time degraded.
  degraded_s_by_mode  sim seconds in each ControllerStatus.degraded_mode other than none (velocity_margin,
                    velocity, orientation, position, force; derivation note D27).
  qp_solve_us_*     percentiles of controller_status.solve_time in microseconds.
  tau_*             from /uvms/tau header stamps (sim time); *_wall: same from bag log times.
  e2e_latency_ms_*  end-to-end latency wrench -> tau: controller_status.e2e_latency, from the publication
                    of the wrench sample a cycle used (its DDS source timestamp) to the publication of that
                    cycle's tau, one system clock, causal, never negative (cycles without a source timestamp
                    left out); null for a bag without the field
  e2e_latency_log_ms_*  the recorder's view: tau log time minus log time of the /uvms/wrench message whose
                    header.stamp equals tau.source_stamp (exact match in ns; unmatched tau counted in
                    e2e_latency_matched / _unmatched); adds the recorder's own delays and can be negative
                    when the recorder takes the tau before the wrench
  torque_compute_ms_*  controller_status.compute_time: the torque cycle's own wall time in the graph (its
                    start -> tau ready: input snapshot and core step, with any time the node waited for a
                    core meanwhile), the part of e2e_latency spent in the cycle; null for a headless run
Graph-only quantities (bag log times, wrench -> tau latency, the graph's cycle times) are null for a run
without them (a headless run: RunArrays' None fields, RunMeta's None values).

Time origin: header stamps are sim time, and a stamp of s ns is the scenario's time t = s / 1e9 with no
offset: the simulator stamps every message with step_count * physics_dt, counting from 0 when the run
starts (uvms_sim/simulator_node.py, _sim_time_fields; /clock is 0 until sim time starts), and the
controllers evaluate their references at that /clock time. The headless loop runs t = k * physics_dt from
0 as well. f_d(t) is therefore evaluated at the absolute stamps; figures plot against seconds from the
run's first stamp.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from uvms_cbf_control.status import SLACK_TOLERANCE, ControlStatus, DegradedMode, Uncertified
from uvms_scenario.task import ERROR_NAMES

from .bounds import effective_bounds, error_ratio
from .run_arrays import RunArrays
from .run_params import RunParams

SLACK_TOL = SLACK_TOLERANCE  # |slack| above this: the CBF row was relaxed in that cycle (the controller's)


@dataclass(frozen=True)
class RunMeta:
    """What the source of a run knows besides its arrays (a bag; a headless run has none of it)."""

    bag_name: str | None
    bag_path: str | None
    duration_wall_s: float | None  # bag log-time span
    namespace: str | None  # the graph's, in the bag
    message_counts: Mapping[str, int] | None  # per topic
    warnings: tuple[str, ...] = ()


# ------------------------------------------------------------------------------------------- helpers


def percentile(x, q):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.percentile(x, q)) if x.size else None


def finite_ms(seconds):
    """The finite entries of an array of seconds, in ms; None for None (a field the run lacks)."""
    return None if seconds is None else seconds[np.isfinite(seconds)] * 1e3


def finite_or_none(v):
    if v is None:
        return None
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    v = float(v)
    return v if np.isfinite(v) else None


def period_stats(t_ns):
    """Rate and period statistics of a stamp series (ns): rate_hz, period_ms_p50/p99, max_gap_ms."""
    t = np.asarray(t_ns, dtype=np.int64)
    if t.size < 2:
        return {"rate_hz": None, "period_ms_p50": None, "period_ms_p99": None, "max_gap_ms": None}
    d_ms = np.diff(t).astype(float) * 1e-6
    span_s = (t[-1] - t[0]) * 1e-9
    return {
        "rate_hz": (t.size - 1) / span_s if span_s > 0 else None,
        "period_ms_p50": percentile(d_ms, 50),
        "period_ms_p99": percentile(d_ms, 99),
        "max_gap_ms": float(np.max(d_ms)),
    }


def e2e_latencies_ms(tau_source_ns, tau_log_ns, wrench_stamp_ns, wrench_log_ns):
    """(latencies ms of matched tau, number of unmatched tau). Match: wrench.header.stamp == source_stamp.

    With duplicate wrench stamps the earliest log time is used.
    """
    first_log = {}
    for s, lg in zip(np.asarray(wrench_stamp_ns).tolist(), np.asarray(wrench_log_ns).tolist()):
        if s not in first_log or lg < first_log[s]:
            first_log[s] = lg
    lat, unmatched = [], 0
    for s, lg in zip(np.asarray(tau_source_ns).tolist(), np.asarray(tau_log_ns).tolist()):
        w = first_log.get(s)
        if w is None:
            unmatched += 1
        else:
            lat.append((lg - w) * 1e-6)
    return np.asarray(lat, dtype=float), unmatched


# ------------------------------------------------------------------------------------------ concerns


def identity(params: RunParams, meta: RunMeta) -> dict:
    return {"scenario": params.name or meta.bag_name, "bag": meta.bag_path}


def span(arrays: RunArrays, meta: RunMeta) -> dict:
    stamps = [x.stamp_ns for x in (arrays.contact, arrays.controller, arrays.tau) if len(x.stamp_ns)]
    t_first = min(int(s[0]) for s in stamps)
    t_last = max(int(s[-1]) for s in stamps)
    return {
        "duration_s": (t_last - t_first) * 1e-9,
        "duration_wall_s": meta.duration_wall_s,
        "namespace": meta.namespace,  # the graph's, in the bag (None: a headless run)
    }


def force(arrays: RunArrays, params: RunParams) -> dict:
    """The true force against f_d(t) and the force limits; contact."""
    c, ks = arrays.contact, arrays.kinematic
    f_d_t = params.desired_force_at(c.stamp_ns)  # f_d(t) at the contact_true samples
    f_d_0 = params.desired_force_at(np.zeros(1, dtype=np.int64))
    out = {
        "force_min_N": float(np.min(c.f)),
        "force_max_N": float(np.max(c.f)),
        "contact_lost": bool(not np.all(c.in_contact)),
        "contact_lost_samples": int(np.count_nonzero(~c.in_contact)),
        "f_d_N": None if f_d_0 is None else float(f_d_0[0]),  # at the scenario's t = 0
        "f_d_min_N": None if f_d_t is None or not f_d_t.size else float(np.min(f_d_t)),
        # the true wall stiffness left the controller's design interval contact.k_range (robustness study)
        "k_outside_range": params.k_outside_range,
        "f_d_max_N": None if f_d_t is None or not f_d_t.size else float(np.max(f_d_t)),
        "f_min_N": params.f_min,
        "f_max_N": params.f_max,
    }
    if ks is not None and len(ks.f_measured):
        out["force_measured_min_N"] = float(np.nanmin(ks.f_measured))
        out["force_measured_max_N"] = float(np.nanmax(ks.f_measured))
    return out


def task_errors(arrays: RunArrays, params: RunParams) -> tuple[dict, list[str]]:
    """Errors against their bounds and the raw barriers (status messages primary, the scenario's bounds
    where a status has no valid bound); (metrics, notes)."""
    cs, c = arrays.controller, arrays.contact
    ratios, barriers, notes = [], [], []
    for src in (cs, arrays.kinematic):
        if src is None or not len(src.e):
            continue
        lo, hi = effective_bounds(src.e_lower, src.e_upper, params.M_lo, params.M_hi)
        ratios.append(error_ratio(src.e, lo, hi))
        barriers.append(src.b)
    r = np.vstack(ratios)
    b_all = np.vstack(barriers)
    out = {
        "max_error_ratio_measured": float(np.max(r)),  # the controller's view (noisy e_f)
        "min_barrier_measured": float(np.min(b_all)),
    }
    # Safety is judged on the plant: e_f from the ground-truth force (the statuses' e_f carries the
    # F/T noise), e_y .. e_o3 from the statuses (computed from the noise-free state).
    f_d_t = params.desired_force_at(c.stamp_ns)
    if f_d_t is not None:
        lo_f, hi_f = effective_bounds(cs.e_lower[:1], cs.e_upper[:1], params.M_lo, params.M_hi)
        e_f_true = c.f - f_d_t
        r_f_true = error_ratio(e_f_true, lo_f[0, 0], hi_f[0, 0])
        r = np.hstack([np.full((r.shape[0], 1), float(np.max(r_f_true))), r[:, 1:]])
        b_f_true = (e_f_true + lo_f[0, 0]) * (hi_f[0, 0] - e_f_true)  # paper eq. (15) on the true e_f
        out["min_barrier"] = float(min(np.min(b_f_true), np.min(b_all[:, 1:])))
    else:
        notes.append("f_d unknown: e_f ratio and barrier from the measured force")
        out["min_barrier"] = out["min_barrier_measured"]
    out["max_error_ratio"] = float(np.max(r))
    per = np.max(r, axis=0)
    out["max_error_ratio_per_coord"] = {n: finite_or_none(v) for n, v in zip(ERROR_NAMES, per)}
    return out, notes


def velocity_errors(arrays: RunArrays) -> dict:
    xi = arrays.controller.xi
    return {"max_xi": float(np.nanmax(np.abs(xi))) if xi.size and np.any(np.isfinite(xi)) else None}


def qp(arrays: RunArrays) -> dict:
    """The torque QP: solves, failures, slack, residual, rejected inputs, solve times."""
    cs = arrays.controller
    sl = cs.slack
    solve_us = cs.solve_time * 1e6
    attempted = ~delayed_mask(arrays)  # a DELAYED cycle did not attempt the QP (D32)
    return {
        "qp_solves": int(len(cs.qp_ok)),
        "qp_infeasible": int(np.count_nonzero(~cs.qp_ok & attempted)),
        "slack_max": float(np.nanmax(np.abs(sl))) if sl.size and np.any(np.isfinite(sl)) else 0.0,
        "slack_cycles": (
            int(np.count_nonzero(np.any(np.nan_to_num(np.abs(sl)) > SLACK_TOL, axis=1)))
            if sl.ndim == 2 and sl.size
            else 0
        ),
        "residual_max": float(np.nanmax(cs.residual)) if len(cs.residual) else None,
        "controller_inputs_bad": int(np.count_nonzero(~cs.inputs_ok)),
        "qp_solve_us_p50": percentile(solve_us, 50),
        "qp_solve_us_p99": percentile(solve_us, 99),
        "qp_solve_us_max": float(np.max(solve_us)) if solve_us.size else None,
    }


LATE_FLAG_CYCLES = 10  # a late start must be flagged (DELAY) by a cycle within this many after it


def delayed_mask(arrays: RunArrays) -> np.ndarray:
    """Per torque cycle: status DELAYED (False throughout for a run without statuses)."""
    st = arrays.controller.status
    if st is None:
        return np.zeros(len(arrays.controller.qp_ok), dtype=bool)
    return np.asarray(st) == int(ControlStatus.DELAYED)


def deadlines(arrays: RunArrays) -> dict:
    """Whether the graph kept its deadlines: DELAYED cycles, and from the plant's reports the measured
    actuation delays, the commands that never acted and those that started later than assumed."""
    cs = arrays.controller
    delayed = int(np.count_nonzero(delayed_mask(arrays)))
    out = {
        "delayed_cycles": delayed,
        "delayed_fraction": delayed / len(cs.qp_ok) if len(cs.qp_ok) else None,
        "actuation_delay_ms_p50": None,
        "actuation_delay_ms_p99": None,
        "actuation_delay_ms_max": None,
        "commands_not_applied": None,
        "late_applications": None,
        "late_unflagged": None,
    }
    ap = arrays.applied
    if ap is None:
        return out
    cmd = np.asarray(ap.source) == 0  # SOURCE_COMMAND
    started = {}
    for c, a in zip(np.asarray(ap.command_ns)[cmd].tolist(), np.asarray(ap.since_ns)[cmd].tolist()):
        started.setdefault(c, a)
    delays_ms = np.array([(a - c) * 1e-6 for c, a in started.items()])
    out["actuation_delay_ms_p50"] = percentile(delays_ms, 50)
    out["actuation_delay_ms_p99"] = percentile(delays_ms, 99)
    out["actuation_delay_ms_max"] = float(np.max(delays_ms)) if delays_ms.size else None
    applied = sum(1 for s in arrays.tau.stamp_ns.tolist() if s in started)
    out["commands_not_applied"] = int(len(arrays.tau.stamp_ns) - applied)
    if cs.lead_hi is None or cs.state_age is None:
        return out
    flags = (
        np.zeros(len(cs.stamp_ns), dtype=np.int64) if cs.uncertified is None else np.asarray(cs.uncertified)
    )
    flagged = (flags & int(Uncertified.DELAY)) != 0
    late = unflagged = 0
    stamps = np.asarray(cs.stamp_ns)
    fallback = delayed_mask(arrays).tolist()  # the damping command claims no hold: not counted
    for i, (stamp, age, lead_hi, damping) in enumerate(
        zip(stamps.tolist(), cs.state_age.tolist(), cs.lead_hi.tolist(), fallback)
    ):
        a = started.get(stamp)
        if a is None or damping or not np.isfinite(lead_hi):
            continue
        lead = (a - stamp) * 1e-9 + age  # from the state's time (stamp - age) to the start
        if lead > lead_hi + 1e-6:  # later than assumed (beyond stamp rounding)
            late += 1
            # a cycle after this one that learnt it: its stamp may precede the start (a cycle computed
            # late, on sim time, after the report of the start arrived), but not by the window's end
            j = int(np.searchsorted(stamps, a, side="left"))
            if not flagged[i + 1 : j + LATE_FLAG_CYCLES].any():
                unflagged += 1
    out["late_applications"], out["late_unflagged"] = late, unflagged
    return out


def tau_timing(arrays: RunArrays) -> dict:
    """Rate, period and gaps of /uvms/tau in sim time (header stamps) and, recorded, in wall time."""
    tau = arrays.tau
    sim = period_stats(tau.stamp_ns)
    wall = period_stats(tau.log_ns if tau.log_ns is not None else [])
    return {
        "tau_rate_hz": sim["rate_hz"],
        "tau_period_ms_p50": sim["period_ms_p50"],
        "tau_period_ms_p99": sim["period_ms_p99"],
        "tau_max_gap_ms": sim["max_gap_ms"],
        "tau_rate_hz_wall": wall["rate_hz"],
        "tau_period_ms_p50_wall": wall["period_ms_p50"],
        "tau_period_ms_p99_wall": wall["period_ms_p99"],
        "tau_max_gap_ms_wall": wall["max_gap_ms"],
    }


def degraded(arrays: RunArrays, slack_cycles: int, period_ms_p50: float | None) -> dict:
    """Sim time the torque layer ran degraded: with a relaxed CBF row (status QP_RELAXED), and per
    DegradedMode other than NONE (derivation note D27); null without a tau period."""
    if period_ms_p50 is None:
        return {"degraded_s": None, "degraded_s_by_mode": None}
    dm = arrays.controller.degraded_mode
    return {
        "degraded_s": slack_cycles * period_ms_p50 * 1e-3,
        "degraded_s_by_mode": {
            m.name.lower(): int(np.count_nonzero(dm == int(m))) * period_ms_p50 * 1e-3
            for m in DegradedMode
            if m
        },
    }


def latency(arrays: RunArrays) -> dict:
    """wrench -> tau latency: the recorder's view from the bag log times, the controller's own
    (ControllerStatus.e2e_latency), and the torque cycle's share of it (compute_time)."""
    tau, w, cs = arrays.tau, arrays.wrench, arrays.controller
    out = {}
    if w is not None and tau.log_ns is not None:
        lat, unmatched = e2e_latencies_ms(tau.source_ns, tau.log_ns, w.stamp_ns, w.log_ns)
        out["e2e_latency_log_ms_p50"] = percentile(lat, 50)
        out["e2e_latency_log_ms_p99"] = percentile(lat, 99)
        out["e2e_latency_log_ms_max"] = float(np.max(lat)) if lat.size else None
        out["e2e_latency_matched"] = int(lat.size)
        out["e2e_latency_unmatched"] = int(unmatched)
    else:
        for k in ("p50", "p99", "max"):
            out[f"e2e_latency_log_ms_{k}"] = None
        out["e2e_latency_matched"] = out["e2e_latency_unmatched"] = None
    e2e_ms = finite_ms(cs.e2e_latency)
    known = e2e_ms is not None and e2e_ms.size
    for k, q in (("p50", 50), ("p99", 99)):
        out[f"e2e_latency_ms_{k}"] = percentile(e2e_ms, q) if known else None
    out["e2e_latency_ms_max"] = float(np.max(e2e_ms)) if known else None
    out["e2e_latency_ms_min"] = float(np.min(e2e_ms)) if known else None
    compute_ms = finite_ms(cs.compute_time)  # cycle start -> tau ready
    for k, q in (("p50", 50), ("p99", 99)):
        known = compute_ms is not None and compute_ms.size
        out[f"torque_compute_ms_{k}"] = percentile(compute_ms, q) if known else None
    return out


def certificate(arrays: RunArrays) -> dict:
    """The controller's own certificate (derivation note D28) over the torque cycles: the fraction of cycles
    certified by both layers (the kinematic layer's flags of the same tick joined by stamp), the sim time
    not certified by reason, and the number of such cycles; null for a run that does not carry it (a bag
    recorded before the certificate)."""
    cs, ks = arrays.controller, arrays.kinematic
    if cs.uncertified is None or not len(cs.uncertified):
        return {"certified_fraction": None, "uncertified_cycles": None, "uncertified_s_by_reason": None}
    flags = np.asarray(cs.uncertified, dtype=np.int64)
    if ks is not None and ks.uncertified is not None and len(ks.stamp_ns):
        # the kinematic tick at or before each torque cycle's stamp (equal stamps at equal rates)
        i = np.clip(np.searchsorted(ks.stamp_ns, cs.stamp_ns, side="right") - 1, 0, len(ks.stamp_ns) - 1)
        flags = flags | np.asarray(ks.uncertified, dtype=np.int64)[i]
    period = period_stats(cs.stamp_ns)["period_ms_p50"]
    period_s = (period or 0.0) * 1e-3
    return {
        "certified_fraction": float(np.mean(flags == 0)),
        "uncertified_cycles": int(np.count_nonzero(flags)),
        "uncertified_s_by_reason": {
            f.name.lower(): int(np.count_nonzero(flags & int(f))) * period_s for f in Uncertified
        },
    }


def message_counts(meta: RunMeta) -> dict:
    counts = meta.message_counts
    return {"message_counts": None if counts is None else dict(sorted(counts.items()))}


# ------------------------------------------------------------------------------------------ composed


def compute_metrics(arrays: RunArrays, params: RunParams, meta: RunMeta) -> tuple[dict, list[str]]:
    """(metrics, notes): every concern's values (numbers finite or None), and what the analysis could not
    know (notes for the report's warnings)."""
    errors, notes = task_errors(arrays, params)
    qp_values = qp(arrays)
    timing = tau_timing(arrays)
    out = {
        **identity(params, meta),
        **span(arrays, meta),
        **force(arrays, params),
        **errors,
        **velocity_errors(arrays),
        **qp_values,
        **timing,
        **degraded(arrays, qp_values["slack_cycles"], timing["tau_period_ms_p50"]),
        **latency(arrays),
        **deadlines(arrays),
        **certificate(arrays),
        **message_counts(meta),
    }
    for k, v in out.items():
        if not isinstance(v, (dict, str, type(None))):
            out[k] = finite_or_none(v)
    return out, notes
