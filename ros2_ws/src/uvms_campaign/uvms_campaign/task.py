"""One campaign run: the base scenario with the run's overrides, validated, run headless, judged; a row.

execute(task) never raises for a problem of the run itself: a scenario the validator rejects is a row with
status REJECTED and the validator's one-line reason; an exception inside the closed loop is ERROR with the
exception's type and message; a state that stops being finite is DIVERGED (judged unsafe). Everything in a
row is plain JSON-able data (the store writes it as one SQLite row). The same function runs in a local
process pool and on Dask workers, so it takes and returns only picklable plain values.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Mapping

from uvms_analysis.verdict import judge
from uvms_headless.loop import run_headless
from uvms_headless.report import headless_report
from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import scenario_from_dict
from uvms_scenario.schema import ScenarioError
from uvms_scenario.task import ERROR_NAMES

from .rows import METRIC_COLUMNS, RunStatus
from .sampler import OverrideError, apply_overrides


@dataclasses.dataclass(frozen=True)
class RunTask:
    run_id: str  # "<sample_id:05d>-<label>"
    sample_id: int
    cell: int
    label: str
    seed: int
    base_source: Mapping  # the base scenario's completed source (plain dicts and lists)
    base_path: str
    overrides: Mapping  # dotted key -> value, applied in order (uvms_campaign.sampler.run_overrides)
    draws: Mapping  # dotted key -> the sample's recorded draw (uvms_campaign.sampler.Sample.draws)
    limit_mps: float | None = None  # a current along the limit: the limit along its direction (m/s)
    limit_fraction: float | None = None  # and its peak over that limit


def run_id_of(sample_id: int, label: str) -> str:
    return f"{sample_id:05d}-{label}"


def _finite(v):
    if isinstance(v, bool) or v is None:
        return v
    v = float(v)
    return v if math.isfinite(v) else None


def metrics_row(rep: Mapping, sim_s: float) -> dict:
    """The metric columns of a row from a report dict (uvms_analysis.report.compute_report): its values,
    and THE verdict on them (uvms_analysis.verdict.judge): safe, the violated conditions (the task's bounds
    and the controller's barrier, slack and QP conditions) and the reasons."""
    verdict = judge(rep)
    per = rep["max_error_ratio_per_coord"]
    row = {
        "force_min_N": _finite(rep["force_min_N"]),
        "force_max_N": _finite(rep["force_max_N"]),
        "max_error_ratio": _finite(rep["max_error_ratio"]),
        **{f"ratio_{n}": _finite(per[n]) for n in ERROR_NAMES},
        "max_xi": _finite(rep["max_xi"]),
        "min_barrier": _finite(rep["min_barrier"]),
        "slack_max": _finite(rep["slack_max"]),
        "slack_cycles": rep["slack_cycles"],
        "qp_failures": rep["qp_infeasible"],
        "contact_lost": bool(rep["contact_lost"]),
        "k_outside_range": bool(rep["k_outside_range"]),
        "safe": verdict.safe,
        "violations": json.dumps(sorted(c.value for c in verdict.violated)),
        "unsafe_reasons": json.dumps(list(verdict.reasons)),
        "sim_s": float(sim_s),
        "bounds_kept": verdict.bounds_kept,
        "certified": verdict.certified,
        "certified_fraction": _finite(rep.get("certified_fraction")),
        "cycles": rep.get("qp_solves"),
        "uncertified_cycles": rep.get("uncertified_cycles"),
        "uncertified_s_by_reason": (
            None
            if rep.get("uncertified_s_by_reason") is None
            else json.dumps({k: _finite(v) for k, v in rep["uncertified_s_by_reason"].items()})
        ),
    }
    return row


def design_columns(scenario) -> dict:
    """Where the run stands against the scenario's design envelope (derivation note D30)."""
    return {
        "outside_design": bool(scenario.outside_design),
        "current_outside_design": bool(scenario.current_outside_design),
        "k_outside_range": bool(scenario.k_outside_range),
    }


def _empty_metrics() -> dict:
    return dict.fromkeys(METRIC_COLUMNS)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if not isinstance(exc, (ScenarioError, OverrideError)) else text


def execute(task: RunTask) -> dict:
    """Run one task; the row (plain values): run_id, sample_id, cell, label, seed, status, reason, the
    METRIC_COLUMNS and wall_s (this run's wall time)."""
    t0 = time.perf_counter()
    row = {
        "run_id": task.run_id,
        "sample_id": task.sample_id,
        "cell": task.cell,
        "label": task.label,
        "seed": task.seed,
        "status": RunStatus.OK.value,
        "reason": None,
        **_empty_metrics(),
        "limit_mps": task.limit_mps,
        "limit_fraction": task.limit_fraction,
    }
    try:
        raw = apply_overrides(task.base_source, task.overrides)
        scenario = scenario_from_dict(raw, task.base_path)
        row.update(design_columns(scenario))
        assembly = assemble(scenario)
    except (ScenarioError, OverrideError) as exc:
        row.update(status=RunStatus.REJECTED.value, reason=_one_line(exc), wall_s=time.perf_counter() - t0)
        return row
    except Exception as exc:  # noqa: BLE001 - a bug below the validator (a bad input is a ScenarioError)
        row.update(status=RunStatus.ERROR.value, reason=_one_line(exc), safe=False)
        row["wall_s"] = time.perf_counter() - t0
        return row
    try:
        ts = run_headless(scenario, assembly=assembly)
    except Exception as exc:  # noqa: BLE001 - a failed run is a row with its error, never a crashed campaign
        row.update(status=RunStatus.ERROR.value, reason=_one_line(exc), safe=False)
        row["wall_s"] = time.perf_counter() - t0
        return row
    sim_s = float(ts.t_phys[-1]) if len(ts.t_phys) else 0.0
    n = int(round(scenario.duration / scenario.rates.physics_dt))
    if len(ts.t_phys) < n + 1:
        row.update(
            status=RunStatus.DIVERGED.value,
            reason=f"state not finite after {sim_s:.3f} s of {scenario.duration:g} s",
        )
    try:
        _, _, rep = headless_report(ts, scenario)
        row.update(metrics_row(rep, sim_s))
    except Exception as exc:  # noqa: BLE001 - a report that cannot be computed is the row's error
        if row["status"] == RunStatus.OK.value:
            row.update(status=RunStatus.ERROR.value, reason=f"report: {_one_line(exc)}")
    if row["status"] != RunStatus.OK.value:
        row["safe"] = False
    row["wall_s"] = time.perf_counter() - t0
    return row
