"""When the torque layer's commands act, from the plant's own reports (derivation note D32), pure numpy.

In the free-running graph the command stamped c (the cycle's tick) acts from a = c + d until the next
one acts: d lumps the state's age, the cycle, the transport and the plant's own tick, and varies with the
machine's load. The plant reports, with every state, which command acts and since when
(uvms_msgs/AppliedCommand: the command's stamp and `acting_since`), so every delay d_j = a_j - c_j is
measured. The timeline keeps them and gives the torque layer:

  * delay_bounds(): [d_lo, d_hi] = the minimum and the DELAY_QUANTILE quantile of the last LAG_WINDOW
    measured delays (1 s of cycles); before the first measurement [0, design max_delay]; a command that
    starts later than its cycle assumed is counted (take_late);
  * mean_input(t0, t1): the mean command over [t0, t1] with its per-DOF half-width: exact up to the newest
    report, and after it anywhere between the commands that may have started (the acting one and every
    later one issued at least d_lo earlier);
  * schedule(t_from, d): the piecewise-constant commands acting from t_from on, the reported ones at their
    reported times and the pending ones (issued, not yet reported acting) from c_j + d, for the prediction
    of the state at the application time of this cycle's command.

Synchronous operation (the headless loop, the lockstep graph) has no timeline: the command computed for a
state acts from that state's time for one period, d = 0 by construction.
Times are int nanoseconds of the plant's clock (the header stamps) in and float seconds out.
"""

from __future__ import annotations

import collections
import math

import numpy as np

LAG_WINDOW = 100  # measured delays kept (1 s of cycles at 100 Hz)
DELAY_QUANTILE = 1.0  # the stated quantile of the recent delays the rows assume (d_hi: their largest); a
# later start is reported by the plant and makes the cycle that learns it uncertified (DELAY)
ISSUED_KEPT = 64  # commands kept for the reports to name (0.64 s at 100 Hz)
NS = 1e-9
LATE_TOL = 1e-9  # s: a start later than assumed by more than rounding


class ActuationTimeline:
    """issue(stamp_ns, tau) after every cycle; report(report_ns, command_ns | None, since_ns, held) for
    every report of the plant (command None: no command acts, the plant applies its safe command tau = 0,
    or, held, holds its state until the first command acts)."""

    def __init__(self, n_dof: int, max_delay: float, window: int = LAG_WINDOW):
        self.n_dof = int(n_dof)
        self.max_delay = float(max_delay)
        self.issued = collections.OrderedDict()  # stamp_ns -> tau, in issue order
        self.assumed = {}  # stamp_ns -> the delay bound (s) the cycle that issued it assumed
        self.late = 0  # commands that started later than their cycle assumed, not yet taken (take_late)
        self.lags = collections.deque(maxlen=int(window))
        # (since_ns, stamp_ns | None, tau | None, held): tau None and not held: an unknown command
        self.acting = collections.deque(maxlen=ISSUED_KEPT)
        self.report_ns = None  # the newest report's plant time
        self.zero = np.zeros(self.n_dof)

    def reset(self):
        self.issued.clear()
        self.assumed.clear()
        self.late = 0
        self.lags.clear()
        self.acting.clear()
        self.report_ns = None

    # ------------------------------------------------------------------ inputs
    def issue(self, stamp_ns: int, tau, assumed_delay: float = math.inf) -> None:
        """The command stamped stamp_ns, whose cycle assumed it starts within assumed_delay (s) of it."""
        self.issued[int(stamp_ns)] = np.array(tau, float)
        self.assumed[int(stamp_ns)] = float(assumed_delay)
        while len(self.issued) > ISSUED_KEPT:
            old, _ = self.issued.popitem(last=False)
            self.assumed.pop(old, None)

    def take_late(self) -> int:
        """Commands reported to start later than their cycle assumed since the last call (their cycles'
        hold claims did not hold: the next cycle is not certified, DELAY, one period late like the
        disturbance's check)."""
        late, self.late = self.late, 0
        return late

    def report(self, report_ns: int, command_ns: int | None, since_ns: int, held: bool = False) -> None:
        """The plant at report_ns applies the command stamped command_ns (None: its safe command, or held:
        it holds its state) since since_ns. A report older than the newest is ignored; a new acting command
        is recorded with its delay (unknown stamps, e.g. another controller's, act with an unknown tau)."""
        report_ns, since_ns = int(report_ns), int(since_ns)
        if self.report_ns is not None and report_ns < self.report_ns:
            return
        self.report_ns = report_ns
        key = None if command_ns is None else int(command_ns)
        held = bool(held) and key is None
        if self.acting and self.acting[-1][:2] == (since_ns, key) and self.acting[-1][3] == held:
            return
        if key is None:
            tau = None if held else self.zero
        else:
            tau = self.issued.get(key)
            if tau is not None:
                lag = (since_ns - key) * NS
                self.lags.append(lag)
                if lag > self.assumed.get(key, math.inf) + LATE_TOL:
                    self.late += 1
        self.acting.append((since_ns, key, tau, held))

    # ------------------------------------------------------------------ what they give
    @property
    def measured(self) -> bool:
        return bool(self.lags)

    def delay_bounds(self) -> tuple[float, float]:
        """[d_lo, d_hi] (s) of the recent delays; [0, max_delay] before any was measured."""
        if not self.lags:
            return 0.0, self.max_delay
        lags = np.fromiter(self.lags, float, len(self.lags))
        hi = float(lags.max()) if DELAY_QUANTILE >= 1.0 else float(np.quantile(lags, DELAY_QUANTILE))
        return max(0.0, float(lags.min())), hi

    def acting_at(self, t_ns: int):
        """(since_ns, stamp_ns, tau, held) of the reported command acting at t_ns (None if unknown)."""
        found = None
        for entry in self.acting:
            if entry[0] <= t_ns:
                found = entry
            else:
                break
        return found

    def pending(self, after_stamp):
        """[(stamp_ns, tau)] issued after the command stamped after_stamp (None: every issued command)."""
        return [(s, tau) for s, tau in self.issued.items() if after_stamp is None or s > after_stamp]

    def mean_input(self, t0_ns: int, t1_ns: int):
        """(mean, half_width) per DOF of the command over [t0, t1], or None if what acted is unknown (no
        report covers t0, an acting command's tau is unknown, or the plant was held)."""
        t0_ns, t1_ns = int(t0_ns), int(t1_ns)
        if self.report_ns is None or not t1_ns > t0_ns:
            return None
        first = self.acting_at(t0_ns)
        if first is None or first[2] is None:
            return None
        known_end = min(t1_ns, self.report_ns)
        total = np.zeros(self.n_dof)
        t, tau, stamp = t0_ns, first[2], first[1]
        for since, s, tau_j, _ in self.acting:
            if since <= t0_ns:
                continue
            if since >= known_end:
                break
            total += (since - t) * tau
            if tau_j is None:
                return None
            t, tau, stamp = since, tau_j, s
        span = t1_ns - t0_ns
        if known_end > t:
            total += (known_end - t) * tau
        half = np.zeros(self.n_dof)
        tail = t1_ns - max(known_end, t0_ns)
        if tail > 0:  # after the newest report: the acting command or any later one that may have started
            d_lo = self.delay_bounds()[0]
            candidates = [tau] + [tau_j for s, tau_j in self.pending(stamp) if s + d_lo / NS <= t1_ns]
            lo, hi = np.min(candidates, axis=0), np.max(candidates, axis=0)
            total += tail * 0.5 * (lo + hi)
            half = tail * 0.5 * (hi - lo) / span
        return total / span, half

    def schedule(self, t_from_ns: int, delay: float):
        """[(start_ns, tau)] acting from t_from on (tau None: the plant holds its state): the reported
        actings, then the pending commands from their stamp + delay (never before the newest report nor
        before the one before them). Empty if the command acting at t_from is unknown."""
        t_from_ns = int(t_from_ns)
        start = self.acting_at(t_from_ns)
        if start is None or (start[2] is None and not start[3]):
            return []
        out = [(t_from_ns, start[2])]
        stamp = start[1]
        for since, s, tau_j, held in self.acting:
            if since > t_from_ns:
                if tau_j is None and not held:
                    break
                out.append((since, tau_j))
                stamp = s
        earliest = max(out[-1][0], self.report_ns or t_from_ns)
        for s, tau_j in self.pending(stamp):
            begin = max(earliest, s + int(round(delay / NS)))
            out.append((begin, tau_j))
            earliest = begin
        return out


def predict_state(
    model, q, zeta, t0_ns: int, horizon: float, inputs, delta, lambda_I, substep: float = 0.005
):
    """The nominal plant's (q, zeta) at t0 + horizon from (q, zeta) at t0 under the piecewise-constant
    commands inputs [(start_ns, tau)] (ActuationTimeline.schedule; tau None: the plant holds its state)
    and the disturbance delta held, the contact wrench lambda_I held: explicit Euler on the Lie group
    (paper eq. (7) with the nominal model, derivation note D32) in steps of at most `substep` s that never
    straddle a command's start. (q, zeta) unchanged for horizon <= 0 or without inputs."""
    q, zeta = np.array(q, float), np.array(zeta, float)
    if not horizon > 0.0 or not inputs:
        return q, zeta
    t_end = int(t0_ns) + int(round(horizon / NS))
    starts = [s for s, _ in inputs] + [t_end]
    t = int(t0_ns)
    for j, (_, tau) in enumerate(inputs):
        seg_end = min(max(starts[j + 1], t), t_end)
        length = (seg_end - t) * NS
        if length > 0.0 and tau is not None:
            n = max(1, math.ceil(length / substep - 1e-9))
            h = length / n
            for _ in range(n):
                zeta_dot = model.forward_dynamics(q, zeta, tau - delta, lambda_I)
                zeta = zeta + h * zeta_dot
                q = model.integrate_configuration(q, zeta, h)
        t = seg_end
        if t >= t_end:
            break
    return q, zeta
