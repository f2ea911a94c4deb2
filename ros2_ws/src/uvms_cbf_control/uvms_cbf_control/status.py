"""What a controller cycle decided, as an enum carried in results and status messages.

The values equal the STATUS_* constants of uvms_msgs/KinematicStatus and uvms_msgs/ControllerStatus
(a test checks it). Every decision is taken in the core from explicit arguments (input ages, solver
outcome); nothing anywhere decides by reading a human-readable message.
"""

import enum

# |slack| above this (row units) is a relaxed CBF row: the controller's QP_RELAXED, the certificate's SLACK
# and the analysis's verdict use this one threshold (OSQP's tolerance residue on an inactive row is below it)
SLACK_TOLERANCE = 1e-7


class ControlStatus(enum.IntEnum):
    OK = 0  # computed from fresh inputs; every CBF row held without slack
    QP_RELAXED = 1  # QP solved, but a CBF row needed slack: that row's guarantee is not kept
    STALE_STATE = 2  # a state sample (odom, joints, wrench) older than stale_timeout: output held
    STALE_REFERENCE = 3  # zeta_r older than stale_timeout + one kinematic period: tracking zeta_r = 0
    NONFINITE_INPUT = 4  # a non-finite input reached the core: output held
    QP_FAILED = 5  # no checked QP solution: documented fallback tau
    MODEL_ERROR = 6  # the model could not be evaluated: previous tau held
    DELAYED = 7  # the state or the command's application later than the design's max_delay, or a missed
    # deadline: the damping fallback, safe under any hold (derivation note D32)


# The statuses of a torque cycle whose inputs were not usable: ControllerStatus.inputs_ok is false for them
# (dynamic_cbf_node publishes it, the headless report computes it).
INPUT_PROBLEMS = (ControlStatus.STALE_STATE, ControlStatus.STALE_REFERENCE, ControlStatus.NONFINITE_INPUT)


class DegradedMode(enum.IntEnum):
    """How far the torque layer has left its guarantee in a cycle (dynamic.row_set: prioritized,
    derivation note D27). Values equal the DEGRADED_* constants of uvms_msgs/ControllerStatus; higher is
    more severe: rows are relaxed lowest priority first, so a mode implies the ones below it were tried."""

    NONE = 0  # every row held with its full robust margin
    VELOCITY_MARGIN = 1  # a velocity row's robust margin was capped (worst-case disturbance > one period)
    ORIENTATION = 2  # an orientation energy row needed slack
    POSITION = 3  # a position energy row needed slack
    FORCE = 4  # the force energy row (contact, f_min, f_max) needed slack
    VELOCITY = 5  # a velocity row needed slack (relaxed last: it bounds every DOF's acceleration)


class Uncertified(enum.IntFlag):
    """Why a cycle is not certified: which of its layer's stated conditions did not hold (derivation note
    D28). Values equal the UNCERTIFIED_* constants of uvms_msgs/KinematicStatus and ControllerStatus. A
    cycle is certified when none holds (Uncertified(0))."""

    SLACK = 1  # a CBF row needed slack
    QP_FAILED = 2  # no checked QP solution: fallback tau
    INPUTS = 4  # stale, non-finite or rejected inputs, or the model could not be evaluated: output held
    MARGIN = 8  # a robust velocity margin did not fit in its interval (capped)
    DISTURBANCE = 16  # the last period's disturbance left the set the rows assumed (checked one period late)
    FORCE_ESTIMATE = 32  # the F/T measurement contradicts the force estimate's noise bound or rate model
    STIFFNESS = 64  # the force seen through the kinematics is not in k_range
    BARRIER = 128  # the state is outside the certified set: a task barrier <= 0 on the force estimate
    DELAY = 256  # an input older than the delay the rows were designed for, or a missed deadline
    NOT_ROBUST = 512  # the paper profile (its rows take no force-estimate bound and no disturbance set), or
    # a layer's CBF rows switched off (an ablation): no guarantee is stated


def reasons_text(flags: Uncertified) -> str:
    """'slack+margin' for people (the flags themselves travel as the integer)."""
    return "+".join(f.name.lower() for f in Uncertified if f in flags) or "certified"
