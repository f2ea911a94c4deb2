"""RunArrays: what the analysis of one run reads, as numpy arrays (one type for both kinds of run).

A recorded run (from_bag: the bag's topics) and a headless run (uvms_headless.report.headless_arrays: its
TimeSeries) both build it; metrics, the verdict and the figures read nothing else. Stamps are sim time in
integer ns (header stamps; the scenario's time origin, see uvms_analysis.metrics).

A field a kind of run does not have is None, by type, never missing: the bag log times (log_ns) and the
graph's own timings (ControllerSamples.compute_time, e2e_latency) of a headless run; the wrench of a
headless run (its F/T samples are not a topic); the kinematic status when it was not recorded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_ros_common import topics


@dataclass(frozen=True)
class ContactSamples:
    """/uvms/contact_true: the ground-truth normal force."""

    stamp_ns: np.ndarray
    log_ns: np.ndarray | None  # bag log times (None: a headless run)
    f: np.ndarray  # N
    in_contact: np.ndarray  # bool


@dataclass(frozen=True)
class ControllerSamples:
    """/uvms/controller_status: one entry per torque-layer cycle."""

    stamp_ns: np.ndarray
    log_ns: np.ndarray | None
    e: np.ndarray  # (m, 6) the torque layer's errors
    e_lower: np.ndarray  # (m, 6) -e_lower < e
    e_upper: np.ndarray  # (m, 6) e < e_upper
    b: np.ndarray  # (m, 6) raw barriers
    b_k: np.ndarray
    b_d: np.ndarray
    b_v: np.ndarray
    xi: np.ndarray  # (m, 10)
    qp_ok: np.ndarray  # bool
    slack: np.ndarray  # (m, rows)
    degraded_mode: np.ndarray  # int, uvms_cbf_control.status.DegradedMode
    residual: np.ndarray
    solve_time: np.ndarray  # s, wall
    compute_time: np.ndarray | None  # s, the graph's torque cycle (None: a headless run)
    e2e_latency: np.ndarray | None  # s, wrench -> tau over DDS (None: a headless run, a bag before issue 13)
    inputs_ok: np.ndarray  # bool
    uncertified: np.ndarray | None  # int, uvms_cbf_control.status.Uncertified (None: a bag without it)
    status: np.ndarray | None = None  # int, uvms_cbf_control.status.ControlStatus
    state_age: np.ndarray | None = None  # s (None: a headless run, ages 0)
    lead_hi: np.ndarray | None = None  # s, the free-running graph's assumed lead (D32; None: not recorded)


@dataclass(frozen=True)
class AppliedSamples:
    """/uvms/applied_command: what the plant applied and since when (recorded graph runs, D32)."""

    stamp_ns: np.ndarray
    source: np.ndarray  # int, the message's SOURCE_* value
    command_ns: np.ndarray  # the acting tau's header stamp (0 unless SOURCE_COMMAND)
    since_ns: np.ndarray


@dataclass(frozen=True)
class TauSamples:
    """/uvms/tau."""

    stamp_ns: np.ndarray
    log_ns: np.ndarray | None
    source_ns: np.ndarray  # the stamp of the wrench sample the cycle used
    tau: np.ndarray  # (m, 10)


@dataclass(frozen=True)
class WrenchSamples:
    """/uvms/wrench: the measured F/T samples (recorded runs only)."""

    stamp_ns: np.ndarray
    log_ns: np.ndarray
    force: np.ndarray  # (n, 3)


@dataclass(frozen=True)
class KinematicSamples:
    """/uvms/kinematic_status: one entry per kinematic tick."""

    stamp_ns: np.ndarray
    log_ns: np.ndarray | None
    e: np.ndarray  # (k, 6) errors with the measured force
    e_lower: np.ndarray
    e_upper: np.ndarray
    b: np.ndarray
    b_scaled: np.ndarray
    b_k: np.ndarray
    f_measured: np.ndarray
    f_desired: np.ndarray  # f_d(t) the controller used
    uncertified: np.ndarray | None  # int, uvms_cbf_control.status.Uncertified (None: a bag without it)


@dataclass(frozen=True)
class RunArrays:
    contact: ContactSamples
    controller: ControllerSamples
    tau: TauSamples
    wrench: WrenchSamples | None  # None: a headless run
    kinematic: KinematicSamples | None  # None: not recorded (or no sample)
    applied: AppliedSamples | None = None  # None: a headless run, or a bag recorded before the topic

    def t0_ns(self) -> int:
        """The run's first stamp (contact, controller status or tau), 0 for a run without samples."""
        firsts = [int(s.stamp_ns[0]) for s in (self.contact, self.controller, self.tau) if len(s.stamp_ns)]
        return min(firsts) if firsts else 0

    def status_samples(self) -> tuple[KinematicSamples | ControllerSamples, str]:
        """(samples, topic) of the errors and bounds at the finest rate: the kinematic status if recorded,
        else the controller status."""
        if self.kinematic is not None and len(self.kinematic.e):
            return self.kinematic, topics.KINEMATIC_STATUS
        return self.controller, topics.CONTROLLER_STATUS


# The topics from_bag reads: every bag must have the first four; the kinematic status is read when present.
REQUIRED_TOPICS = (topics.TAU, topics.CONTROLLER_STATUS, topics.CONTACT_TRUE, topics.WRENCH)


def from_bag(bag) -> RunArrays:
    """The RunArrays of an open bag (uvms_analysis.bagio.Bag holding REQUIRED_TOPICS)."""
    data = bag.read(REQUIRED_TOPICS + (topics.KINEMATIC_STATUS, topics.APPLIED_COMMAND))
    c, cs = data[topics.CONTACT_TRUE], data[topics.CONTROLLER_STATUS]
    tau, w = data[topics.TAU], data[topics.WRENCH]
    ks = data.get(topics.KINEMATIC_STATUS)  # optional topic: absent from the dict when not recorded
    ap = data.get(topics.APPLIED_COMMAND)
    return RunArrays(
        contact=ContactSamples(
            stamp_ns=c.stamp_ns, log_ns=c.log_ns, f=c.field("f"), in_contact=c.field("in_contact", bool)
        ),
        controller=ControllerSamples(
            stamp_ns=cs.stamp_ns,
            log_ns=cs.log_ns,
            e=cs.field("e"),
            e_lower=cs.field("e_lower"),
            e_upper=cs.field("e_upper"),
            b=cs.field("b"),
            b_k=cs.field("b_k"),
            b_d=cs.field("b_d"),
            b_v=cs.field("b_v"),
            xi=cs.field("xi"),
            qp_ok=cs.field("qp_ok", bool),
            slack=cs.field("slack"),
            degraded_mode=cs.field("degraded_mode", int),
            residual=cs.field("residual"),
            solve_time=cs.field("solve_time"),
            compute_time=cs.field("compute_time"),
            # graph runs since issue 13 (None for an older bag without the field)
            e2e_latency=cs.field("e2e_latency") if cs.msgs and hasattr(cs.msgs[0], "e2e_latency") else None,
            inputs_ok=cs.field("inputs_ok", bool),
            uncertified=optional_field(cs, "uncertified"),
            status=cs.field("status", int),
            state_age=cs.field("state_age"),
            lead_hi=optional_field(cs, "lead_hi", float),
        ),
        applied=None
        if ap is None or not len(ap)
        else AppliedSamples(
            stamp_ns=ap.stamp_ns,
            source=ap.field("source", int),
            command_ns=np.asarray([stamp_ns(m.command_stamp) for m in ap.msgs], dtype=np.int64),
            since_ns=np.asarray([stamp_ns(m.acting_since) for m in ap.msgs], dtype=np.int64),
        ),
        tau=TauSamples(
            stamp_ns=tau.stamp_ns,
            log_ns=tau.log_ns,
            source_ns=np.asarray([stamp_ns(m.source_stamp) for m in tau.msgs], dtype=np.int64),
            tau=tau.field("tau"),
        ),
        wrench=WrenchSamples(
            stamp_ns=w.stamp_ns,
            log_ns=w.log_ns,
            force=np.column_stack(
                [w.field("wrench.force.x"), w.field("wrench.force.y"), w.field("wrench.force.z")]
            ),
        ),
        kinematic=None
        if ks is None or not len(ks)
        else KinematicSamples(
            stamp_ns=ks.stamp_ns,
            log_ns=ks.log_ns,
            e=ks.field("e"),
            e_lower=ks.field("e_lower"),
            e_upper=ks.field("e_upper"),
            b=ks.field("b"),
            b_scaled=ks.field("b_scaled"),
            b_k=ks.field("b_k"),
            f_measured=ks.field("f_measured"),
            f_desired=ks.field("f_desired"),
            uncertified=optional_field(ks, "uncertified"),
        ),
    )


def optional_field(samples, name, dtype=int):
    """samples.field(name) as dtype, or None for a recording made before the field existed."""
    return samples.field(name, dtype) if samples.msgs and hasattr(samples.msgs[0], name) else None


def stamp_ns(stamp) -> int:
    """builtin_interfaces/Time -> int ns."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
