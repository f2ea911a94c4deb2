"""analyze BAG: safety / timing report (report.json) and figures of one recorded run.

Definitions (all computed from the recording; no control math beyond these):
  duration_s        sim-time span (header stamps) of /uvms/contact_true, /uvms/controller_status, /uvms/tau;
                    duration_wall_s is the bag log-time span.
  force_min_N/max_N ground-truth normal force f of /uvms/contact_true.
  contact_lost      true if any /uvms/contact_true sample has in_contact false.
  k_outside_range   true when the scenario's true stiffness (contact.k or a scheduled k) lies outside
                    contact.k_range (null without a valid scenario.yaml); a warning says so.
  f_d_N             desired force f_d(t) at the scenario's t = 0; f_d_min_N / f_d_max_N: its range over
                    the /uvms/contact_true sample times. f_d(t) is uvms_scenario.reference.desired_force of
                    the bag's scenario.yaml (loaded and validated with uvms_scenario.scenario.load_scenario).
                    scenario.yaml present but not valid: its force.f_d taken as a constant (with a
                    warning); missing: f_d unknown (null), the e_f ratio falls back to the statuses' e.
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
  qp_solves         number of /uvms/controller_status cycles; qp_infeasible: cycles with qp_ok false.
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
  safe              contact never lost AND f_min <= f <= f_max (scenario.yaml) AND max_error_ratio < 1
                    AND max_xi < 1 AND min_barrier >= 0 AND slack_max <= SLACK_TOL AND qp_infeasible == 0.
                    An unknown quantity (no scenario f_min/f_max, NaN values) makes the run NOT safe;
                    unsafe_reasons says why.

Time origin: header stamps are sim time, and a stamp of s ns is the scenario's time t = s / 1e9 with no
offset: the simulator stamps every message with step_count * physics_dt, counting from 0 when the run
starts (uvms_sim/simulator_node.py, _sim_time_fields; /clock is 0 until sim time starts), and the
controllers evaluate their references at that /clock time. The headless loop runs t = k * physics_dt from
0 as well. f_d(t) is therefore evaluated at the absolute stamps; figures plot against seconds from the
run's first stamp.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from uvms_cbf_control.status import DegradedMode
from uvms_ros_common import topics
from uvms_scenario import reference as scenario_reference
from uvms_scenario.task import ERROR_NAMES

from .bagio import BagError, open_bag, read_scenario

SLACK_TOL = 1e-9
REQUIRED_TOPICS = (topics.TAU, topics.CONTROLLER_STATUS, topics.CONTACT_TRUE, topics.WRENCH)
OPTIONAL_TOPICS = (
    topics.KINEMATIC_STATUS,
    topics.ZETA_R,
    topics.ODOM,
    topics.JOINT_STATES,
    topics.SIM_STATUS,
    topics.CLOCK,
)
FIGURES = (
    "fig2_force.png",
    "fig3_errors.png",
    "fig4_velocity_errors.png",
    "barriers.png",
    "qp_solve_time_hist.png",
    "tau_period_hist.png",
)


# ------------------------------------------------------------------------------------- scenario


def scenario_get(sc: dict, *keys, default=None):
    """First present value among dotted keys (schema not final: several spellings accepted)."""
    for key in keys:
        cur = sc
        ok = True
        for k in key.split("."):
            if isinstance(cur, dict) and k in cur:
                cur = cur[k]
            else:
                ok = False
                break
        if ok and cur is not None:
            return cur
    return default


def scenario_params(sc: dict) -> dict:
    """Scenario parameters the analysis uses, each None when absent or malformed."""

    def num(v):
        try:
            return float(v)
        except (TypeError, ValueError):
            return None

    def vec(v, n):
        if v is None:
            return None
        try:
            a = np.asarray(v, dtype=float).ravel()
        except (TypeError, ValueError):
            return None
        if a.size == 1:
            return np.full(n, float(a[0]))
        return a if a.size == n else None

    return {
        "name": scenario_get(sc, "name", "scenario.name", "scenario"),
        "f_d": num(scenario_get(sc, "force.f_d", "f_d", "force.f_desired")),
        "f_min": num(scenario_get(sc, "force.f_min", "f_min", "force.f_lo")),
        "f_max": num(scenario_get(sc, "force.f_max", "f_max", "force.f_hi")),
        "M_lo": vec(scenario_get(sc, "bounds.M_lo", "bounds.Mlo", "M_lo", "Mlo"), 6),
        "M_hi": vec(scenario_get(sc, "bounds.M_hi", "bounds.Mhi", "M_hi", "Mhi"), 6),
        "rho": vec(scenario_get(sc, "dynamic.rho", "rho"), 10),
    }


def bag_scenario(bag_dir) -> tuple[object | None, str | None]:
    """(Scenario, None) when the bag's scenario.yaml loads and validates, else (None, warning or None).

    A missing file gives (None, None): read_scenario already warns about it."""
    p = Path(bag_dir) / "scenario.yaml"
    if not p.is_file():
        return None, None
    from uvms_scenario.scenario import load_scenario

    try:
        return load_scenario(str(p)), None
    except Exception as exc:  # ScenarioError (one line) or anything a malformed file provokes
        return None, (
            f"{p} does not validate ({exc}); f_d(t) unknown: the file's force.f_d is used as a constant "
            "where it is a number"
        )


def run_params(raw: dict, scenario=None) -> dict:
    """scenario_params plus f_d_of_t: t (s, scenario time, array) -> f_d (N), or None when unknown.

    With a validated Scenario every value comes from it (defaults filled) and f_d(t) is
    uvms_scenario.reference.desired_force; without one, the raw mapping's force.f_d (when a number) is
    taken as a constant, as before time-varying profiles existed."""
    if scenario is not None:
        from uvms_scenario.scenario import thaw

        params = scenario_params(thaw(scenario.source))
        params["name"] = scenario.name

        def f_d_of_t(t):
            return np.asarray(scenario_reference.desired_force(scenario, t), dtype=float)

        params["f_d_of_t"] = f_d_of_t
        params["f_d"] = float(f_d_of_t(np.zeros(1))[0])
        params["k_outside_range"] = bool(scenario.k_outside_range)
        return params
    params = scenario_params(raw)
    f_d = params.get("f_d")
    params["f_d_of_t"] = None if f_d is None else (lambda t: np.full(np.shape(t), f_d, dtype=float))
    return params


def stamps_to_scenario_s(stamp_ns) -> np.ndarray:
    """Sim-time stamps (int ns) -> scenario time t (s): the same origin, see the module docstring."""
    return np.asarray(stamp_ns, dtype=np.int64) / 1e9


def desired_force_at(params: dict, stamp_ns):
    """f_d at sample stamps (int ns of sim time), or None when the scenario's f_d is unknown."""
    fn = params.get("f_d_of_t")
    if fn is None and params.get("f_d") is not None:
        f_d = float(params["f_d"])
        return np.full(np.shape(stamp_ns), f_d)
    if fn is None:
        return None
    return np.asarray(fn(stamps_to_scenario_s(stamp_ns)), dtype=float).reshape(np.shape(stamp_ns))


# ------------------------------------------------------------------------- pure computations


def percentile(x, q):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.percentile(x, q)) if x.size else None


def finite_ms(seconds):
    """The finite entries of an array of seconds, in ms; None for None (a field the bag lacks)."""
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


def effective_bounds(e_lower, e_upper, M_lo=None, M_hi=None):
    """Status bounds, with the scenario's where a status bound is not > 0 (or not finite)."""
    lo = np.array(e_lower, dtype=float, copy=True)
    hi = np.array(e_upper, dtype=float, copy=True)
    if M_lo is not None:
        bad = ~(np.isfinite(lo) & (lo > 0))
        lo[bad] = np.broadcast_to(M_lo, lo.shape)[bad]
    if M_hi is not None:
        bad = ~(np.isfinite(hi) & (hi > 0))
        hi[bad] = np.broadcast_to(M_hi, hi.shape)[bad]
    return lo, hi


def error_ratio(e, e_lower, e_upper):
    """e_i / e_upper_i where e_i >= 0, -e_i / e_lower_i where e_i < 0 (elementwise, same shape as e).

    A bound that is not > 0 gives inf for a non-zero error on its side (0 for e_i == 0).
    """
    e = np.asarray(e, dtype=float)
    bound = np.where(e >= 0, np.asarray(e_upper, float), np.asarray(e_lower, float))
    mag = np.abs(e)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(bound > 0, mag / np.where(bound > 0, bound, 1.0), np.where(mag > 0, np.inf, 0.0))
    return np.where(np.isnan(e), np.nan, r)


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


def safety_verdict(rep: dict) -> tuple[bool, list]:
    """(safe, reasons) from report values; unknown (None) values count as not safe."""
    reasons = []

    def need(key, ok, text):
        v = rep.get(key)
        if v is None:
            reasons.append(f"{key} unknown")
        elif not ok(v):
            reasons.append(text.format(v=v))

    need(
        "contact_lost",
        lambda v: not v,
        "contact_lost: in_contact false in " + str(rep.get("contact_lost_samples")) + " sample(s)",
    )
    fmin, fmax = rep.get("f_min_N"), rep.get("f_max_N")
    if fmin is None or fmax is None:
        reasons.append("force limits f_min/f_max unknown (scenario.yaml lacks force.f_min/f_max)")
    else:
        need("force_min_N", lambda v: v >= fmin, "force_min_N {v:.6g} < f_min " + f"{fmin:g}")
        need("force_max_N", lambda v: v <= fmax, "force_max_N {v:.6g} > f_max " + f"{fmax:g}")
    need("max_error_ratio", lambda v: v < 1.0, "max_error_ratio {v:.6g} >= 1 (error left its bound)")
    need("max_xi", lambda v: v < 1.0, "max_xi {v:.6g} >= 1 (velocity error left rho)")
    need("min_barrier", lambda v: v >= 0.0, "min_barrier {v:.6g} < 0")
    need("slack_max", lambda v: v <= SLACK_TOL, "slack_max {v:.3g} > " + f"{SLACK_TOL:g} (CBF row relaxed)")
    need("qp_infeasible", lambda v: v == 0, "qp_infeasible = {v} cycles with qp_ok false")
    return (not reasons), reasons


def compute_report(a: dict, params: dict, meta: dict) -> dict:
    """Report dict from extracted arrays `a` (see extract()), scenario params and bag meta. Pure."""
    rep: dict = {"scenario": params.get("name") or meta.get("bag_name"), "bag": meta.get("bag_path")}
    c, cs, tau, w = a["contact"], a["cs"], a["tau"], a["wrench"]
    ks = a.get("ks")

    stamps = [x["stamp_ns"] for x in (c, cs, tau) if len(x["stamp_ns"])]
    t_first = min(int(s[0]) for s in stamps)
    t_last = max(int(s[-1]) for s in stamps)
    rep["duration_s"] = (t_last - t_first) * 1e-9
    rep["duration_wall_s"] = meta.get("duration_wall_s")
    rep["namespace"] = meta.get("namespace")  # the graph's, in the bag (None: a headless run)

    f = c["f"]
    rep["force_min_N"] = float(np.min(f))
    rep["force_max_N"] = float(np.max(f))
    rep["contact_lost"] = bool(not np.all(c["in_contact"]))
    rep["contact_lost_samples"] = int(np.count_nonzero(~c["in_contact"]))
    f_d_t = desired_force_at(params, c["stamp_ns"])  # f_d(t) at the contact_true samples
    f_d_0 = desired_force_at(params, np.zeros(1, dtype=np.int64))
    rep["f_d_N"] = None if f_d_0 is None else float(f_d_0[0])  # at the scenario's t = 0
    rep["f_d_min_N"] = None if f_d_t is None or not f_d_t.size else float(np.min(f_d_t))
    # the true wall stiffness left the controller's design interval contact.k_range (robustness study)
    rep["k_outside_range"] = params.get("k_outside_range")
    rep["f_d_max_N"] = None if f_d_t is None or not f_d_t.size else float(np.max(f_d_t))
    rep["f_min_N"] = params.get("f_min")
    rep["f_max_N"] = params.get("f_max")
    if ks is not None and len(ks["f_measured"]):
        rep["force_measured_min_N"] = float(np.nanmin(ks["f_measured"]))
        rep["force_measured_max_N"] = float(np.nanmax(ks["f_measured"]))

    # errors vs bounds (status messages primary, scenario where the status has no valid bound)
    ratios, barriers, notes = [], [], []
    for src in (cs, ks):
        if src is None or not len(src["e"]):
            continue
        lo, hi = effective_bounds(src["e_lower"], src["e_upper"], params.get("M_lo"), params.get("M_hi"))
        ratios.append(error_ratio(src["e"], lo, hi))
        barriers.append(src["b"])
    r = np.vstack(ratios)
    rep["max_error_ratio_measured"] = float(np.max(r))  # the controller's view (noisy e_f)
    # Safety is judged on the plant: e_f from the ground-truth force (the statuses' e_f carries the
    # F/T noise), e_y .. e_o3 from the statuses (computed from the noise-free state).
    b_all = np.vstack(barriers)
    rep["min_barrier_measured"] = float(np.min(b_all))  # the controller's view (noisy e_f)
    if f_d_t is not None:
        lo_f, hi_f = effective_bounds(
            cs["e_lower"][:1], cs["e_upper"][:1], params.get("M_lo"), params.get("M_hi")
        )
        e_f_true = f - f_d_t
        r_f_true = error_ratio(e_f_true, lo_f[0, 0], hi_f[0, 0])
        r = np.hstack([np.full((r.shape[0], 1), float(np.max(r_f_true))), r[:, 1:]])
        b_f_true = (e_f_true + lo_f[0, 0]) * (hi_f[0, 0] - e_f_true)  # paper eq. (15) on the true e_f
        rep["min_barrier"] = float(min(np.min(b_f_true), np.min(b_all[:, 1:])))
    else:
        notes.append("f_d unknown: e_f ratio and barrier from the measured force")
        rep["min_barrier"] = rep["min_barrier_measured"]
    rep["max_error_ratio"] = float(np.max(r))
    per = np.max(r, axis=0)
    rep["max_error_ratio_per_coord"] = {n: finite_or_none(v) for n, v in zip(ERROR_NAMES, per)}

    xi = cs["xi"]
    rep["max_xi"] = float(np.nanmax(np.abs(xi))) if xi.size and np.any(np.isfinite(xi)) else None
    rep["qp_solves"] = int(len(cs["qp_ok"]))
    rep["qp_infeasible"] = int(np.count_nonzero(~cs["qp_ok"]))
    sl = cs["slack"]
    rep["slack_max"] = float(np.nanmax(np.abs(sl))) if sl.size and np.any(np.isfinite(sl)) else 0.0
    rep["slack_cycles"] = (
        int(np.count_nonzero(np.any(np.nan_to_num(np.abs(sl)) > SLACK_TOL, axis=1)))
        if sl.ndim == 2 and sl.size
        else 0
    )
    rep["residual_max"] = float(np.nanmax(cs["residual"])) if len(cs["residual"]) else None
    rep["controller_inputs_bad"] = int(np.count_nonzero(~cs["inputs_ok"]))
    solve_us = cs["solve_time"] * 1e6
    rep["qp_solve_us_p50"] = percentile(solve_us, 50)
    rep["qp_solve_us_p99"] = percentile(solve_us, 99)
    rep["qp_solve_us_max"] = float(np.max(solve_us)) if solve_us.size else None

    # Graph-only quantities (bag log times, wrench -> tau latency) are null when the arrays have no log
    # times (a headless run: uvms_bringup.headless_cli).
    sim = period_stats(tau["stamp_ns"])
    wall = period_stats(tau["log_ns"] if tau.get("log_ns") is not None else [])
    rep["tau_rate_hz"] = sim["rate_hz"]
    rep["tau_period_ms_p50"] = sim["period_ms_p50"]
    # time the torque layer ran degraded (a CBF row relaxed: status QP_RELAXED), sim seconds
    p50 = sim["period_ms_p50"]
    rep["degraded_s"] = None if p50 is None else rep["slack_cycles"] * p50 * 1e-3
    # per DegradedMode (derivation note D27): sim seconds in each mode other than NONE
    dm = cs.get("degraded_mode")
    rep["degraded_s_by_mode"] = (
        None
        if p50 is None or dm is None
        else {m.name.lower(): int(np.count_nonzero(dm == int(m))) * p50 * 1e-3 for m in DegradedMode if m}
    )
    rep["tau_period_ms_p99"] = sim["period_ms_p99"]
    rep["tau_max_gap_ms"] = sim["max_gap_ms"]
    rep["tau_rate_hz_wall"] = wall["rate_hz"]
    rep["tau_period_ms_p50_wall"] = wall["period_ms_p50"]
    rep["tau_period_ms_p99_wall"] = wall["period_ms_p99"]
    rep["tau_max_gap_ms_wall"] = wall["max_gap_ms"]

    if w is not None and w.get("log_ns") is not None and tau.get("log_ns") is not None:
        lat, unmatched = e2e_latencies_ms(tau["source_ns"], tau["log_ns"], w["stamp_ns"], w["log_ns"])
        rep["e2e_latency_log_ms_p50"] = percentile(lat, 50)
        rep["e2e_latency_log_ms_p99"] = percentile(lat, 99)
        rep["e2e_latency_log_ms_max"] = float(np.max(lat)) if lat.size else None
        rep["e2e_latency_matched"] = int(lat.size)
        rep["e2e_latency_unmatched"] = int(unmatched)
    else:
        for k in ("p50", "p99", "max"):
            rep[f"e2e_latency_log_ms_{k}"] = None
        rep["e2e_latency_matched"] = rep["e2e_latency_unmatched"] = None
    e2e_ms = finite_ms(cs.get("e2e_latency"))
    for k, q in (("p50", 50), ("p99", 99)):
        rep[f"e2e_latency_ms_{k}"] = None if e2e_ms is None or not e2e_ms.size else percentile(e2e_ms, q)
    rep["e2e_latency_ms_max"] = None if e2e_ms is None or not e2e_ms.size else float(np.max(e2e_ms))
    rep["e2e_latency_ms_min"] = None if e2e_ms is None or not e2e_ms.size else float(np.min(e2e_ms))
    # the part of that latency the torque cycle itself took (cycle start -> tau ready)
    compute_ms = finite_ms(cs.get("compute_time"))
    for k, q in (("p50", 50), ("p99", 99)):
        rep[f"torque_compute_ms_{k}"] = (
            None if compute_ms is None or not compute_ms.size else percentile(compute_ms, q)
        )

    counts = meta.get("message_counts", {})
    rep["message_counts"] = None if counts is None else dict(sorted(counts.items()))
    for k in list(rep):
        if k != "message_counts" and not isinstance(rep[k], (dict, str, type(None))):
            rep[k] = finite_or_none(rep[k])
    rep["safe"], rep["unsafe_reasons"] = safety_verdict(rep)
    rep["slack_tolerance"] = SLACK_TOL
    if rep.get("k_outside_range"):
        notes.append("the true wall stiffness is outside contact.k_range: the run is outside the guarantee")
    rep["warnings"] = list(meta.get("warnings", [])) + notes
    return rep


# -------------------------------------------------------------------------------------- I/O


def extract(bag) -> dict:
    """Read the bag into plain numpy arrays (dict of dicts) used by compute_report and the plots."""
    data = bag.read(REQUIRED_TOPICS + (topics.KINEMATIC_STATUS,))
    c, cs = data[topics.CONTACT_TRUE], data[topics.CONTROLLER_STATUS]
    tau, w = data[topics.TAU], data[topics.WRENCH]
    out = {
        "contact": {
            "stamp_ns": c.stamp_ns,
            "log_ns": c.log_ns,
            "f": c.field("f"),
            "in_contact": c.field("in_contact", bool),
        },
        "cs": {
            "stamp_ns": cs.stamp_ns,
            "log_ns": cs.log_ns,
            "e": cs.field("e"),
            "e_lower": cs.field("e_lower"),
            "e_upper": cs.field("e_upper"),
            "b": cs.field("b"),
            "b_k": cs.field("b_k"),
            "b_d": cs.field("b_d"),
            "b_v": cs.field("b_v"),
            "xi": cs.field("xi"),
            "qp_ok": cs.field("qp_ok", bool),
            "slack": cs.field("slack"),
            "degraded_mode": cs.field("degraded_mode", int),
            "residual": cs.field("residual"),
            "solve_time": cs.field("solve_time"),
            "compute_time": cs.field("compute_time"),
            # graph runs since issue 13 (None for an older bag without the field)
            "e2e_latency": cs.field("e2e_latency")
            if cs.msgs and hasattr(cs.msgs[0], "e2e_latency")
            else None,
            "inputs_ok": cs.field("inputs_ok", bool),
        },
        "tau": {
            "stamp_ns": tau.stamp_ns,
            "log_ns": tau.log_ns,
            "source_ns": np.asarray(
                [m.source_stamp.sec * 1_000_000_000 + m.source_stamp.nanosec for m in tau.msgs],
                dtype=np.int64,
            ),
            "tau": tau.field("tau"),
        },
        "wrench": {
            "stamp_ns": w.stamp_ns,
            "log_ns": w.log_ns,
            "force": np.column_stack(
                [w.field("wrench.force.x"), w.field("wrench.force.y"), w.field("wrench.force.z")]
            ),
        },
        "ks": None,
    }
    ks = data.get(topics.KINEMATIC_STATUS)
    if ks is not None and len(ks):
        out["ks"] = {
            "stamp_ns": ks.stamp_ns,
            "log_ns": ks.log_ns,
            "e": ks.field("e"),
            "e_lower": ks.field("e_lower"),
            "e_upper": ks.field("e_upper"),
            "b": ks.field("b"),
            "b_scaled": ks.field("b_scaled"),
            "b_k": ks.field("b_k"),
            "f_measured": ks.field("f_measured"),
            "f_desired": ks.field("f_desired"),
        }
    return out


def load_run(bag_path, namespace=None):
    """Open, validate and extract a bag: (arrays, params, report). Raises BagError. ``namespace``: the
    graph's namespace in the bag (default: the one the bag's project topics are in)."""
    bag_path = Path(bag_path)
    with open_bag(bag_path, required=REQUIRED_TOPICS, namespace=namespace) as bag:
        arrays = extract(bag)
        sc, warn = read_scenario(bag_path)
        scenario, warn_sc = bag_scenario(bag_path) if not warn else (None, None)
        meta = {
            "bag_name": bag_path.resolve().name,
            "bag_path": str(bag_path.resolve()),
            "duration_wall_s": bag.duration_wall_s,
            "namespace": bag.namespace,
            "message_counts": dict(bag.topic_counts),
            "warnings": [x for x in (warn, warn_sc) if x],
        }
    params = run_params(sc, scenario)
    report = compute_report(arrays, params, meta)
    return arrays, params, report


def atomic_write(out_dir: Path, writer) -> list:
    """Call writer(tmp_dir) to create files, then move them into out_dir; nothing is left on error.

    If out_dir does not exist the whole temp dir is renamed to it; otherwise each file is moved with
    os.replace (atomic per file), after all of them were written successfully.
    """
    out_dir = Path(out_dir)
    parent = out_dir.parent if not out_dir.exists() else out_dir
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".uvms-analysis-", dir=parent))
    try:
        writer(tmp)
        names = sorted(p.name for p in tmp.iterdir())
        if not out_dir.exists():
            os.rename(tmp, out_dir)
        else:
            for n in names:
                os.replace(tmp / n, out_dir / n)
            tmp.rmdir()
        return [out_dir / n for n in names]
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_report_json(path: Path, report: dict) -> None:
    path.write_text(json.dumps(report, indent=2, sort_keys=False, allow_nan=False) + "\n")


SUMMARY_ROWS = (
    ("duration_s", "s", None),
    ("force_min_N", "N", "f_min"),
    ("force_max_N", "N", "f_max"),
    ("f_d_min_N", "N", None),
    ("f_d_max_N", "N", None),
    ("contact_lost", "", "== false"),
    ("max_error_ratio", "", "< 1"),
    ("max_xi", "", "< 1"),
    ("min_barrier", "", ">= 0"),
    ("slack_max", "", f"<= {SLACK_TOL:g}"),
    ("qp_solves", "", None),
    ("qp_infeasible", "", "== 0"),
    ("qp_solve_us_p50", "us", None),
    ("qp_solve_us_p99", "us", None),
    ("tau_rate_hz", "Hz", None),
    ("tau_period_ms_p99", "ms", None),
    ("tau_max_gap_ms", "ms", None),
    ("tau_max_gap_ms_wall", "ms", None),
    ("e2e_latency_ms_p50", "ms", None),
    ("e2e_latency_ms_p99", "ms", None),
    ("torque_compute_ms_p99", "ms", None),
)


def fmt_value(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def summary_text(rep: dict) -> str:
    lines = [f"scenario: {rep.get('scenario')}   bag: {fmt_value(rep.get('bag'))}"]
    w = max(len(k) for k, _, _ in SUMMARY_ROWS)
    lines.append(f"{'key':<{w}}  {'value':>14}  {'unit':<4}  criterion")
    lines.append("-" * (w + 40))
    for k, unit, crit in SUMMARY_ROWS:
        if crit == "f_min":
            crit = f">= f_min = {fmt_value(rep.get('f_min_N'))}"
        elif crit == "f_max":
            crit = f"<= f_max = {fmt_value(rep.get('f_max_N'))}"
        lines.append(f"{k:<{w}}  {fmt_value(rep.get(k)):>14}  {unit:<4}  {crit or ''}")
    for wmsg in rep.get("warnings", []):
        lines.append(f"warning: {wmsg}")
    if rep.get("safe"):
        lines.append("VERDICT: SAFE")
    else:
        lines.append("VERDICT: UNSAFE (" + "; ".join(rep.get("unsafe_reasons", [])) + ")")
    return "\n".join(lines)


EPILOG = """\
examples:
  analyze bags/20250101-120000_paper
  analyze bags/run --out /tmp/run_report --no-plots
  analyze bags/run --quiet --fail-unsafe && echo safe     # prints safe only for a SAFE run

exit codes:
  0  analysed: SAFE, or UNSAFE without --fail-unsafe (the verdict is in report.json and the summary)
  3  analysed, UNSAFE, with --fail-unsafe
  1  unreadable bag (not a bag, cut, missing topics; nothing written)
  2  bad usage
"""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="analyze",
        description="Analyse one recorded UVMS run (rosbag2 MCAP directory): writes report.json "
        "(force range, contact, error/bound ratios, xi, barriers, QP status and timing, tau "
        "rate and gaps, end-to-end latency, SAFE verdict) and PNG figures (paper Figs 2-4, "
        "barriers, QP solve time and tau period histograms), and prints a summary table.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("bag", metavar="BAG", help="rosbag2 directory (metadata.yaml + .mcap + scenario.yaml)")
    p.add_argument("--out", metavar="DIR", default=None, help="output directory (default: the bag directory)")
    p.add_argument("--no-plots", action="store_true", help="write report.json only")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--fail-unsafe", action="store_true", help="exit with code 3 when the verdict is UNSAFE")
    p.add_argument(
        "--namespace",
        metavar="NS",
        default=None,
        help="the graph's namespace in the bag (default: found from the bag's topics, /uvms for a default "
        "run; needed only when a bag holds several graphs)",
    )
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        arrays, params, report = load_run(args.bag, args.namespace)
        out_dir = Path(args.out) if args.out else Path(args.bag)

        def writer(tmp: Path):
            write_report_json(tmp / "report.json", report)
            if not args.no_plots:
                from . import plots

                plots.write_run_figures(tmp, arrays, params, report)

        atomic_write(out_dir, writer)
    except BagError as exc:
        print(f"analyze: error: {exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(summary_text(report))
        print(f"wrote {out_dir / 'report.json'}" + ("" if args.no_plots else f" and {len(FIGURES)} figures"))
    return 3 if (args.fail_unsafe and not report["safe"]) else 0


if __name__ == "__main__":
    sys.exit(main())
