"""The report of one run (report.json): its metrics, THE verdict and the warnings; and the terminal
summary of a report. Pure: the same for a recorded run (uvms_analysis.bag_run) and a headless run
(uvms_headless.report)."""

from __future__ import annotations

from .metrics import SLACK_TOL, RunMeta, compute_metrics
from .run_arrays import RunArrays
from .run_params import RunParams
from .verdict import judge

K_OUTSIDE_RANGE_NOTE = "the true wall stiffness is outside contact.k_range: the run is outside the guarantee"


def compute_report(arrays: RunArrays, params: RunParams, meta: RunMeta) -> dict:
    """report.json's content: the metrics, safe / unsafe_reasons (uvms_analysis.verdict), the slack
    tolerance, and the warnings (the source's, then what the analysis could not know)."""
    metrics, notes = compute_metrics(arrays, params, meta)
    verdict = judge(metrics)
    if metrics["k_outside_range"]:
        notes.append(K_OUTSIDE_RANGE_NOTE)
    return {
        **metrics,
        "safe": verdict.safe,
        "verdict": verdict.label,
        "unsafe_reasons": list(verdict.reasons),
        "bounds_kept": verdict.bounds_kept,
        "certified": verdict.certified,
        "slack_tolerance": SLACK_TOL,
        "warnings": [*meta.warnings, *notes],
    }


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
    ("actuation_delay_ms_p99", "ms", None),
    ("delayed_cycles", "", None),
    ("late_applications", "", None),
    ("certified_fraction", "", "== 1"),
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


def verdict_text(rep: dict) -> str:
    """'SAFE', or the verdict's label with its reasons: 'UNSAFE (reason; reason ...)', 'TIMING FAILURE
    (...)'; a report without a label (written before it) reads UNSAFE when not safe."""
    if rep["safe"]:
        return "SAFE"
    return rep.get("verdict", "UNSAFE") + " (" + "; ".join(rep["unsafe_reasons"]) + ")"


def certificate_text(rep: dict) -> str:
    """The controller's own certificate of a report (derivation note D28), one line."""
    fraction = rep.get("certified_fraction")
    if fraction is None:
        return "not recorded"
    by = {k: v for k, v in (rep.get("uncertified_s_by_reason") or {}).items() if v}
    head = (
        "certified in every cycle"
        if rep.get("certified")
        else f"certified in {100.0 * fraction:.2f} % of cycles"
    )
    return head + ("; not certified " + ", ".join(f"{k} {v:.2f} s" for k, v in by.items()) if by else "")


def summary_text(rep: dict) -> str:
    lines = [f"scenario: {rep['scenario']}   bag: {fmt_value(rep['bag'])}"]
    w = max(len(k) for k, _, _ in SUMMARY_ROWS)
    lines.append(f"{'key':<{w}}  {'value':>14}  {'unit':<4}  criterion")
    lines.append("-" * (w + 40))
    for k, unit, crit in SUMMARY_ROWS:
        if crit == "f_min":
            crit = f">= f_min = {fmt_value(rep['f_min_N'])}"
        elif crit == "f_max":
            crit = f"<= f_max = {fmt_value(rep['f_max_N'])}"
        lines.append(f"{k:<{w}}  {fmt_value(rep.get(k)):>14}  {unit:<4}  {crit or ''}")
    lines += [f"warning: {wmsg}" for wmsg in rep["warnings"]]
    lines.append(f"VERDICT: {verdict_text(rep)}")
    lines.append(f"CERTIFICATE: {certificate_text(rep)}")
    return "\n".join(lines)
