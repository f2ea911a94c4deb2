"""Graph twins: chosen runs of a campaign run again through the node graph in lockstep, compared with their
headless twin (`campaign twins DIR`, after `campaign run`).

Which runs: the spec's `twins:` (uvms_campaign.spec.TwinSpec: sample_id % every == offset, its labels), among
the stored runs that completed. For each (one at a time, in sample order; a stored twin is skipped, so the
stage resumes after a kill):

1. the run's exact scenario (what `campaign repro` writes: the base with the run's stored overrides) goes to
   DIR/twins/RUN_ID/scenario.yaml, its duration set to the twin's (TwinSpec.duration or --duration; default
   the run's own);
2. its headless twin: uvms_headless.loop.run_headless on that file, judged (uvms_headless.report,
   uvms_analysis.verdict.judge); at the run's own duration its verdict must equal the stored row's
   (row_verdict_equal: the campaign's rows are reproducible);
3. the graph run: `python -m uvms_bringup.run_graph --scenario FILE --lockstep --duration D --output-dir
   DIR/twins/RUN_ID --bag-name bag --quiet --no-scene --sim-param lockstep_timeout:=T` as a subprocess (the
   campaign stays free of rclpy; run_graph takes a free ROS domain itself; --no-scene: the robot
   description and markers do not enter tau; T = LOCKSTEP_TIMEOUT_S, so that a stall of this shared machine
   does not make the simulator run a period without its tau);
4. the bag's /uvms/tau (uvms_analysis.bagio; header stamp -> control period, `tau` field) against the
   headless tau of the same period, as tests/test_graph_lockstep.py: periods (the headless run's),
   periods_compared (of them with a recorded tau), max_abs_diff over those; the graph run's own verdict
   from its bag (uvms_analysis.bag_run.load_run, THE verdict), and the simulator's lockstep_timeouts.

A twin agrees when its graph run finished, every period has a recorded tau and max_abs_diff <= TWIN_TOL;
its verdicts are equal when safe, bounds_kept, certified and the violated conditions are the same. The
bag is removed after its analysis (--keep-bags keeps it); DIR/twins/RUN_ID keeps scenario.yaml, the graph's
report.json and the node logs' directory is removed with the bag.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence

import numpy as np

from uvms_analysis.bag_run import load_run
from uvms_analysis.bagio import BagError, open_bag
from uvms_analysis.metrics import SLACK_TOL
from uvms_analysis.verdict import judge
from uvms_headless.loop import run_headless
from uvms_headless.report import headless_report
from uvms_ros_common import topics
from uvms_scenario.scenario import load_scenario

from .repro import repro_text, run_scenario_source
from .store import CampaignStore, StoreError
from .summary import TWIN_TOL, is_completed, row_verdict, verdict_of

__all__ = [
    "TWIN_TOL",
    "chosen",
    "compare_tau",
    "departures",
    "explain_twin",
    "recorded_tau",
    "run_twin",
    "run_twins",
]
LOCKSTEP_TIMEOUT_S = 60.0  # the simulator's wait for a period's tau (the ROS parameter's largest value)
TIMEOUT_FACTOR = 40.0  # a graph run gets TIMEOUT_FACTOR x its sim duration + TIMEOUT_BASE_S wall seconds
TIMEOUT_BASE_S = 300.0


def twin_spec(spec: Mapping) -> Mapping | None:
    """The canonical spec's twins section (None: the spec chooses no twins)."""
    return spec.get("twins")


def chosen(spec: Mapping, rows: Sequence[Mapping]) -> list[Mapping]:
    """The completed runs the spec's twins section chooses, by sample id and label order."""
    tw = twin_spec(spec)
    if tw is None:
        return []
    labels = list(tw.get("labels") or spec.get("pair") or [])
    every, offset = int(tw["every"]), int(tw.get("offset", 0))
    out = [
        r
        for r in rows
        if is_completed(r) and r.get("label") in labels and int(r["sample_id"]) % every == offset
    ]
    return sorted(out, key=lambda r: (int(r["sample_id"]), labels.index(r["label"])))


def graph_command(scenario_file, duration: float, out_dir, bag_name: str = "bag") -> list[str]:
    return [
        sys.executable,
        "-m",
        "uvms_bringup.run_graph",
        "--scenario",
        str(scenario_file),
        "--lockstep",
        "--duration",
        repr(float(duration)),
        "--output-dir",
        str(out_dir),
        "--bag-name",
        bag_name,
        "--quiet",
        "--no-scene",
        "--sim-param",
        f"lockstep_timeout:={LOCKSTEP_TIMEOUT_S}",
    ]


def recorded_tau(bag_path, rate_hz: float) -> tuple[dict, int | None]:
    """({control period index: tau (10,)} from the bag's tau header stamps, the simulator's last
    lockstep_timeouts or None)."""
    with open_bag(bag_path, required=(topics.TAU,)) as bag:
        names = [topics.TAU] + ([topics.SIM_STATUS] if bag.has(topics.SIM_STATUS) else [])
        data = bag.read(names)
    tau = data[topics.TAU]
    out = {
        int(round(ns * 1e-9 * rate_hz)): np.asarray(m.tau, dtype=float)
        for ns, m in zip(tau.stamp_ns, tau.msgs, strict=True)
    }
    status = data.get(topics.SIM_STATUS)
    timeouts = int(status.msgs[-1].lockstep_timeouts) if status is not None and len(status) else None
    return out, timeouts


def compare_tau(recorded: Mapping, t, tau, rate_hz: float) -> tuple[int, int, float | None]:
    """(periods, periods compared, max |recorded - headless| over them) of a headless run's (t, tau)."""
    diff = tau_differences(recorded, t, tau, rate_hz)
    compared = int(np.count_nonzero(~np.isnan(diff)))
    return len(diff), compared, float(np.nanmax(diff)) if compared else None


DEPARTURE_THRESHOLDS = (1e-12, 1e-9, 1e-6, 1e-3, 1.0)  # |dtau| levels (N, N m) of `campaign twins --explain`
WINDOW_S = 5.0  # sim s of each window of the explanation


def tau_differences(recorded: Mapping, t, tau, rate_hz: float) -> np.ndarray:
    """max |recorded - headless| per headless period (NaN where the graph recorded no tau; inf where either
    tau is not finite: a disagreement, never a period left out)."""
    out = np.full(len(t), np.nan)
    for j, (ti, row) in enumerate(zip(t, tau, strict=True)):
        k = int(round(float(ti) * rate_hz))
        if k in recorded:
            d = float(np.max(np.abs(recorded[k] - np.asarray(row, dtype=float))))
            out[j] = d if math.isfinite(d) else math.inf
    return out


def cycle_slack(slack) -> np.ndarray:
    """The largest slack of each cycle, from a headless run's slack (one column per row; NaN where a cycle
    has fewer rows or its QP failed, which its iterations show): 0 there."""
    s = np.nan_to_num(np.asarray(slack, dtype=float), nan=0.0)
    return s.max(axis=1) if s.ndim == 2 else s


def departures(t, diff, thresholds=DEPARTURE_THRESHOLDS) -> list[tuple[float, float | None]]:
    """(threshold, the first sim s at which diff exceeds it; None: never) for each threshold."""
    t, diff = np.asarray(t, dtype=float), np.asarray(diff, dtype=float)
    out = []
    for thr in thresholds:
        idx = np.flatnonzero(diff > thr)
        out.append((float(thr), float(t[idx[0]]) if len(idx) else None))
    return out


def verdict_columns(rep: Mapping, prefix: str) -> dict:
    v = judge(rep)
    return {
        f"{prefix}_safe": v.safe,
        f"{prefix}_bounds_kept": v.bounds_kept,
        f"{prefix}_certified": v.certified,
        f"{prefix}_certified_fraction": rep.get("certified_fraction"),
        f"{prefix}_violations": json.dumps(sorted(c.value for c in v.violated)),
    }


def run_graph_process(cmd: list[str], timeout_s: float, log_path) -> tuple[int | None, str]:
    """Run the graph as its own process group; (return code or None on timeout, reason). On a timeout
    only that group (the run_graph process started here and its nodes) is stopped: SIGINT, then SIGKILL;
    on an interrupt of the campaign too, and the interrupt goes on."""
    with open(log_path, "w", encoding="utf-8") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            return proc.wait(timeout=timeout_s), ""
        except subprocess.TimeoutExpired:
            _stop_group(proc)
            return None, f"graph run timed out after {timeout_s:.0f} s wall"
        except KeyboardInterrupt:  # Ctrl-C or SIGTERM of the campaign: its graph (own session) stops too
            _stop_group(proc)
            raise


def _stop_group(proc: subprocess.Popen) -> None:
    """Stop a process group started here: SIGINT (a clean stop, the bag closed), then SIGKILL."""
    for sig, wait in ((signal.SIGINT, 30.0), (signal.SIGKILL, 30.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


def run_twin(
    out_dir, row: Mapping, base_source: Mapping, spec: Mapping, duration: float | None, keep_bag: bool
) -> dict:
    """One twin (the module docstring's steps 1-4): its twins-table row."""
    t0 = time.perf_counter()
    here = os.path.join(os.fspath(out_dir), "twins", row["run_id"])
    shutil.rmtree(here, ignore_errors=True)  # a twin run again starts clean (run_graph refuses a bag dir)
    os.makedirs(here)
    raw = run_scenario_source(base_source, row)
    own = float(raw["duration"])
    d = own if duration is None else float(duration)
    raw["duration"] = d
    scenario_file = os.path.join(here, "scenario.yaml")
    with open(scenario_file, "w", encoding="utf-8") as fh:
        fh.write(repro_text(raw, row, spec))
    out = {
        "run_id": row["run_id"],
        "sample_id": row["sample_id"],
        "label": row["label"],
        "status": "failed",
        "duration_s": d,
    }
    scenario = load_scenario(scenario_file)
    rate = float(scenario.rates.controller_hz)
    ts = run_headless(scenario)
    _, _, rep = headless_report(ts, scenario)
    out.update(verdict_columns(rep, "headless"))
    if abs(d - own) < 1e-9:
        out["row_verdict_equal"] = verdict_of(out, "headless") == row_verdict(row)
    rc, why = run_graph_process(
        graph_command(scenario_file, d, here),
        TIMEOUT_FACTOR * d + TIMEOUT_BASE_S,
        os.path.join(here, "run_graph.log"),
    )
    bag = os.path.join(here, "bag")
    try:
        if rc is None or rc != 0:
            out["reason"] = why or f"run_graph exited with {rc} (see {here}/run_graph.log)"
            return out
        try:
            recorded, timeouts = recorded_tau(bag, rate)
            _, _, graph_rep = load_run(bag)
        except BagError as exc:
            out["reason"] = f"bag: {' '.join(str(exc).split())}"
            return out
        periods, compared, diff = compare_tau(recorded, ts.t, ts.tau, rate)
        out.update(
            status="ok",
            periods=periods,
            periods_compared=compared,
            max_abs_diff=diff,
            lockstep_timeouts=timeouts,
            **verdict_columns(graph_rep, "graph"),
        )
        with open(os.path.join(here, "report.json"), "w", encoding="utf-8") as fh:
            json.dump(graph_rep, fh, indent=1, default=str)
        return out
    finally:
        out["wall_s"] = time.perf_counter() - t0
        if not keep_bag and os.path.isdir(bag):
            shutil.rmtree(bag, ignore_errors=True)


def explain_twin(out_dir, run_id: str) -> dict:
    """Where one twin departs from its headless run: the graph's tau (DIR/twins/RUN_ID/bag; run again with
    its bag kept when the bag is not there) against the headless run's, period by period, beside the
    headless run's own events. {'run_id', 'twin' (a new twins-table row, or None), 'departures',
    'first_slack_s', 'windows': [(t0, t1, max |dtau|, max slack, max OSQP iterations)]}."""
    with CampaignStore(out_dir, create=False) as store:
        spec = store.meta("spec")
        if spec is None:
            raise StoreError(f"{out_dir}: no campaign recorded")
        base = store.meta("base_source")
        row = next((r for r in store.rows() if r["run_id"] == run_id), None)
        if row is None or not is_completed(row):
            raise StoreError(f"{out_dir}: no completed run {run_id!r}")
        here = os.path.join(os.fspath(out_dir), "twins", run_id)
        bag = os.path.join(here, "bag")
        twin = None
        if not os.path.isdir(bag):
            twin = run_twin(
                out_dir, row, base, spec, twin_spec(spec).get("duration") if twin_spec(spec) else None, True
            )
            store.add_twin(twin)
            if twin["status"] != "ok":
                raise StoreError(f"{run_id}: the graph run failed: {twin.get('reason')}")
    scenario = load_scenario(os.path.join(here, "scenario.yaml"))
    rate = float(scenario.rates.controller_hz)
    ts = run_headless(scenario)
    recorded, _ = recorded_tau(bag, rate)
    t = np.asarray(ts.t, dtype=float)
    diff = tau_differences(recorded, t, ts.tau, rate)
    slack = cycle_slack(ts.slack)
    iterations = np.asarray(ts.iterations, dtype=float)
    relaxed = np.flatnonzero(slack > SLACK_TOL)
    windows = []
    for t0 in np.arange(0.0, float(t[-1]) + 1e-9, WINDOW_S):
        m = (t >= t0) & (t < t0 + WINDOW_S)
        if m.any():
            windows.append(
                (
                    float(t0),
                    float(t0 + WINDOW_S),
                    float(np.nanmax(diff[m])),
                    float(slack[m].max()),
                    int(iterations[m].max()),
                )
            )
    return {
        "run_id": run_id,
        "twin": twin,
        "departures": departures(t, diff),
        "first_slack_s": float(t[relaxed[0]]) if len(relaxed) else None,
        "windows": windows,
    }


def run_twins(
    out_dir, duration: float | None = None, limit: int | None = None, keep_bags: bool = False, progress=True
) -> dict:
    """The twins stage over a campaign directory: {'chosen', 'skipped', 'executed', 'failed'}. StoreError
    if DIR holds no campaign or the spec chooses no twins (and no --duration makes up for it: the choice
    is the spec's)."""
    with CampaignStore(out_dir, create=False) as store:
        spec = store.meta("spec")
        if spec is None:
            raise StoreError(f"{out_dir}: no campaign recorded")
        if twin_spec(spec) is None:
            raise StoreError(f"{out_dir}: the campaign's spec has no twins section (twins: {{every: N}})")
        base = store.meta("base_source")
        rows = chosen(spec, store.rows())
        done = {t["run_id"] for t in store.twins()}
        todo = [r for r in rows if r["run_id"] not in done]
        if limit is not None:
            todo = todo[: max(0, int(limit))]
        d = duration if duration is not None else twin_spec(spec).get("duration")
        res = {"chosen": len(rows), "skipped": len(rows) - len(todo), "executed": 0, "failed": 0}
        t0 = time.monotonic()
        for n, row in enumerate(todo, 1):
            twin = run_twin(out_dir, row, base, spec, d, keep_bags)
            store.add_twin(twin)
            res["executed"] += 1
            res["failed"] += twin["status"] != "ok"
            if progress:
                diff = twin.get("max_abs_diff")
                print(
                    f"campaign twins: {n}/{len(todo)} {row['run_id']}: {twin['status']}, "
                    f"{twin.get('periods_compared')}/{twin.get('periods')} periods, max |dtau| "
                    f"{'-' if diff is None else f'{diff:.3g}'}, graph safe {twin.get('graph_safe')}, "
                    f"{twin['wall_s']:.0f} s ({time.monotonic() - t0:.0f} s)",
                    file=sys.stderr,
                    flush=True,
                )
    return res
