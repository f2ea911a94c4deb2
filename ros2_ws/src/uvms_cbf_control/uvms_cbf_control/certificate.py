"""Each layer's certificate of a cycle (derivation note D28), pure: which of its stated conditions did not
hold, as Uncertified flags (Uncertified(0): certified).

Torque layer: every row held without slack (SLACK), a checked QP solution (QP_FAILED), usable inputs
(INPUTS), every robust velocity margin inside its interval (MARGIN), the last period's disturbance inside
the set the rows assumed (DISTURBANCE, checked one period late, D30), the force estimate's assumptions
not contradicted by the measurements (FORCE_ESTIMATE, STIFFNESS, D29), the state inside the certified
set (BARRIER: b_k > 0 on the force estimate's tightened bounds). The paper profile's rows take neither a
force-estimate bound nor a disturbance set: its cycles are NOT_ROBUST.
Kinematic layer: usable inputs, the force estimate's assumptions, every task barrier > 0 on the
tightened bounds; NOT_ROBUST for the paper profile.
"""

from __future__ import annotations

from .force_estimate import ForceEvidence
from .status import ControlStatus, Uncertified

INPUT_STATUSES = (
    ControlStatus.STALE_STATE,
    ControlStatus.STALE_REFERENCE,
    ControlStatus.NONFINITE_INPUT,
    ControlStatus.MODEL_ERROR,
)
EVIDENCE = {
    ForceEvidence.CONSISTENT: Uncertified(0),
    ForceEvidence.MEASUREMENT_INCONSISTENT: Uncertified.FORCE_ESTIMATE,
    ForceEvidence.STIFFNESS_INCONSISTENT: Uncertified.STIFFNESS,
}


def status_flags(status: ControlStatus) -> Uncertified:
    """The flags a cycle's ControlStatus alone decides."""
    if status is ControlStatus.QP_RELAXED:
        return Uncertified.SLACK
    if status is ControlStatus.QP_FAILED:
        return Uncertified.QP_FAILED
    if status in INPUT_STATUSES:
        return Uncertified.INPUTS
    if status is ControlStatus.DELAYED:
        return Uncertified.DELAY
    return Uncertified(0)


def torque_certificate(
    status: ControlStatus,
    robust: bool,
    margin_capped=None,
    disturbance_held: bool | None = None,
    force_evidence: ForceEvidence = ForceEvidence.CONSISTENT,
    b_k: float = float("nan"),
) -> Uncertified:
    flags = status_flags(status)
    if not robust:
        return flags | Uncertified.NOT_ROBUST
    if margin_capped is not None and bool(margin_capped.any()):
        flags |= Uncertified.MARGIN
    if disturbance_held is False:
        flags |= Uncertified.DISTURBANCE
    flags |= EVIDENCE[force_evidence]
    if not b_k > 0.0:  # NaN (no rows evaluated) counts as outside
        flags |= Uncertified.BARRIER
    return flags


def kinematic_certificate(
    status: ControlStatus,
    robust: bool,
    force_evidence: ForceEvidence = ForceEvidence.CONSISTENT,
    barrier_min: float = float("nan"),
) -> Uncertified:
    flags = status_flags(status)
    if not robust:
        return flags | Uncertified.NOT_ROBUST
    flags |= EVIDENCE[force_evidence]
    if not barrier_min > 0.0:
        flags |= Uncertified.BARRIER
    return flags
