"""THE safety verdict of a run: judge(metrics) -> Verdict (SAFE or UNSAFE, which conditions failed, why).

One definition for every tool: analyze and headless (report.json's safe / unsafe_reasons), the campaign
(a run's safe and violations columns) and the tests. A run is SAFE when every Condition holds:

  contact          contact never lost (every /uvms/contact_true sample in contact)
  f_min, f_max     f_min <= f <= f_max for the true force (the scenario's limits)
  e_f .. e_o3      every error strictly inside its bounds, -e_lower < e_i < e_upper (paper eq. (11));
                   e_f from the true force against f_d(t) (uvms_analysis.metrics)
  xi               |xi_i| < 1: the velocity error inside rho (paper eq. (22))
  barrier          min_barrier >= 0 (paper eq. (15))
  slack            no CBF row relaxed: slack_max <= SLACK_TOL
  qp               every attempted QP solved (qp_infeasible == 0)
  deadlines        the graph kept its deadlines: at most TIMING_TOLERANCE of the torque cycles DELAYED
                   (beyond the design's max_delay or a missed deadline: the damping fallback), and every
                   command that started later than its cycle assumed was flagged (late_unflagged == 0;
                   the flagged ones are uncertified, reason DELAY: the certificate's, derivation note D32)

The first ten are the task's bounds (Kind.BOUND: what a campaign's paired comparison compares, "bounds
kept", Verdict.bounds_kept); barrier, slack and qp are the controller's own guarantee (Kind.CONTROLLER);
deadlines is the machine's (Kind.TIMING): a run that failed only it is a TIMING FAILURE, not UNSAFE
(Verdict.label).
Apart from SAFE, the verdict says whether the controller certified every cycle itself
(Verdict.certified, from metrics' certified_fraction; derivation note D28): a run can keep its bounds
without being certified (outside the design), and a certified run that left a bound is a defect of the
certificate. An unknown value (no
scenario force limits, a NaN) fails its condition: the run is then not SAFE, and the reason says so.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass

from uvms_scenario.task import ERROR_NAMES

from .metrics import SLACK_TOL


class Kind(enum.Enum):
    BOUND = "bound"  # a bound of the task the run must keep
    CONTROLLER = "controller"  # the controller's own guarantee (barriers, no slack, every QP solved)
    TIMING = "timing"  # the graph's deadlines (the machine's part, not the controller's)


TIMING_TOLERANCE = 0.01  # fraction of torque cycles that may be delayed or late before a TIMING FAILURE


class Condition(enum.Enum):
    """One condition of the verdict; the value is its name in stored results (campaign violations)."""

    CONTACT = "contact"
    F_MIN = "f_min"
    F_MAX = "f_max"
    E_F = "e_f"
    E_Y = "e_y"
    E_Z = "e_z"
    E_O1 = "e_o1"
    E_O2 = "e_o2"
    E_O3 = "e_o3"
    XI = "xi"
    BARRIER = "barrier"
    SLACK = "slack"
    QP = "qp"
    DEADLINES = "deadlines"

    @property
    def kind(self) -> Kind:
        if self is Condition.DEADLINES:
            return Kind.TIMING
        return Kind.CONTROLLER if self in (Condition.BARRIER, Condition.SLACK, Condition.QP) else Kind.BOUND


BOUNDS = tuple(c for c in Condition if c.kind is Kind.BOUND)
# error coordinate (uvms_scenario.task.ERROR_NAMES) -> its condition
ERROR_CONDITIONS = dict(
    zip(
        ERROR_NAMES,
        (Condition.E_F, Condition.E_Y, Condition.E_Z, Condition.E_O1, Condition.E_O2, Condition.E_O3),
    )
)


@dataclass(frozen=True)
class Verdict:
    safe: bool
    violated: frozenset[Condition]  # the conditions that failed (or are unknown)
    reasons: tuple[str, ...]  # one line each, in the order of the conditions (empty when SAFE)
    # every cycle certified by the controller itself (derivation note D28); None: the run carries no
    # certificate (a recording made before it)
    certified: bool | None = None

    @property
    def bounds_violated(self) -> frozenset[Condition]:
        return frozenset(c for c in self.violated if c.kind is Kind.BOUND)

    @property
    def bounds_kept(self) -> bool:
        """Every task bound kept (from the true errors and force): what a paired comparison compares."""
        return not self.bounds_violated

    @property
    def timing_failed(self) -> bool:
        return Condition.DEADLINES in self.violated

    @property
    def label(self) -> str:
        """SAFE, UNSAFE (a bound or the controller's guarantee), TIMING FAILURE (only the deadlines), or
        UNSAFE, TIMING FAILURE."""
        if self.safe:
            return "SAFE"
        other = any(c.kind is not Kind.TIMING for c in self.violated)
        if not self.timing_failed:
            return "UNSAFE"
        return "UNSAFE, TIMING FAILURE" if other else "TIMING FAILURE"


def judge(m: Mapping) -> Verdict:
    """The verdict on a run's metrics (uvms_analysis.metrics.compute_metrics, or a report.json)."""
    reasons, violated = [], set()

    def need(key, ok, text, conditions):
        v = m.get(key)
        if v is None:
            reasons.append(f"{key} unknown")
        elif not ok(v):
            reasons.append(text.format(v=v))
        else:
            return
        violated.update(conditions)

    need(
        "contact_lost",
        lambda v: not v,
        "contact_lost: in_contact false in " + str(m.get("contact_lost_samples")) + " sample(s)",
        (Condition.CONTACT,),
    )
    fmin, fmax = m.get("f_min_N"), m.get("f_max_N")
    if fmin is None or fmax is None:
        reasons.append("force limits f_min/f_max unknown (no valid scenario)")
        violated.update((Condition.F_MIN, Condition.F_MAX))
    else:
        need(
            "force_min_N",
            lambda v: v >= fmin,
            "force_min_N {v:.6g} < f_min " + f"{fmin:g}",
            (Condition.F_MIN,),
        )
        need(
            "force_max_N",
            lambda v: v <= fmax,
            "force_max_N {v:.6g} > f_max " + f"{fmax:g}",
            (Condition.F_MAX,),
        )
    per = m.get("max_error_ratio_per_coord") or {}
    coords = [c for n, c in ERROR_CONDITIONS.items() if per.get(n) is None or not per[n] < 1.0]
    before = len(reasons)
    need(
        "max_error_ratio",
        lambda v: v < 1.0,
        "max_error_ratio {v:.6g} >= 1 (error left its bound)",
        coords or ERROR_CONDITIONS.values(),
    )
    if len(reasons) == before and coords:  # never from compute_metrics (an unknown ratio: unknown max)
        reasons.append(f"max_error_ratio_per_coord unknown for {', '.join(c.value for c in coords)}")
        violated.update(coords)
    need("max_xi", lambda v: v < 1.0, "max_xi {v:.6g} >= 1 (velocity error left rho)", (Condition.XI,))
    need("min_barrier", lambda v: v >= 0.0, "min_barrier {v:.6g} < 0", (Condition.BARRIER,))
    need(
        "slack_max",
        lambda v: v <= SLACK_TOL,
        "slack_max {v:.3g} > " + f"{SLACK_TOL:g} (CBF row relaxed)",
        (Condition.SLACK,),
    )
    need("qp_infeasible", lambda v: v == 0, "qp_infeasible = {v} cycles with qp_ok false", (Condition.QP,))
    cycles = m.get("qp_solves") or 0
    delayed, unflagged = m.get("delayed_cycles"), m.get("late_unflagged") or 0
    if delayed is None:
        reasons.append("delayed_cycles unknown")
        violated.add(Condition.DEADLINES)
    elif delayed > TIMING_TOLERANCE * cycles or unflagged > 0:
        reasons.append(
            f"deadlines: {delayed} of {cycles} cycle(s) delayed beyond the design's max_delay or a missed "
            f"deadline (> {100 * TIMING_TOLERANCE:g} %: {delayed > TIMING_TOLERANCE * cycles}), "
            f"{unflagged} late command(s) no cycle flagged"
        )
        violated.add(Condition.DEADLINES)
    fraction = m.get("certified_fraction")
    return Verdict(
        safe=not reasons,
        violated=frozenset(violated),
        reasons=tuple(reasons),
        certified=None if fraction is None else fraction == 1.0,
    )
