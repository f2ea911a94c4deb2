"""Benchmark of the controller core (a script, not a test).

    PYTHONPATH=ros2_ws/src/uvms_model:ros2_ws/src/uvms_cbf_control python bench/bench_control.py

Measures, on states recorded from a headless paper-scenario run (so the rows are realistic):
  kinematic_step  : KinematicCBF.step (FK, Jacobian, errors, filter, pseudo-inverse, zeta_r_dot)
  qp_solve        : the QP part of the torque step = TorqueResult.solve_time_s: OSQP update (q, Ax, l)
                    + solve on the ONE persistent object (+ tight re-solve when the fast pass is not
                    accepted) + the row re-check (derivation note D17); measured by calling
                    DynamicCBF.solve_rows on the recorded rows
  osqp_update_solve: TorqueQP.solve alone (OSQP update + one solve, no checks, no re-solve)
  torque_step     : whole 100 Hz ControllerCore.torque_step (sensor->lambda_I, model.terms, rows, QP,
                    checks), wall time around the call in the closed loop
  torque_step_prioritized: the same with dynamic.row_set = prioritized (23 rows, derivation note D27)
  torque_step_default: the same with the scenario's own row set (dynamic.row_set auto: the default
                  controller profile, robust: its rows, the force estimate, the measured disturbance and the
                  certificate, derivation notes D28-D31), timed REPEATS times like torque_step
  *_cpu_us_*      : the same steps in CPU time of the process (time.process_time), not counting the time
                    the process waits for a core on a busy machine
  naive_osqp_ratio: median(new osqp.OSQP() + setup + solve every cycle) / median(osqp_update_solve),
                  same rows, same settings, same run
kinematic_step and torque_step: the median over REPEATS (3) timings of the paper loop in this run, with
the range of their p99 (*_p99_min, *_p99_max).
  *_after_idle_us_*: the same steps when the process slept IDLE_S before each control step, as a graph
                  node sleeps between its ticks (the loop above runs them back to back, caches warm); on a
                  shared VM the first step after a sleep pays for the caches other work evicted meanwhile.
                  after_idle_ratio: torque_step_after_idle_us_p50 / torque_step_us_p50, this run.
Targets: torque_step p99 < 1 ms (issue 13: 300 us), kinematic_step p99 < 150 us, qp_solve p50 < 100 us;
torque_step_default p99 < 1 ms (the default controller's, issue 22).
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(HERE, "..", "ros2_ws", "src")
for p in (
    os.path.join(SRC, "uvms_cbf_control"),
    os.path.join(SRC, "uvms_model"),
    os.path.join(SRC, "uvms_scenario"),
):
    if p not in sys.path:
        sys.path.insert(0, os.path.abspath(p))

import osqp  # noqa: E402

from uvms_cbf_control.core import ControllerCore  # noqa: E402
from uvms_model.sensor import FTSensor, true_wrench_in_sensor  # noqa: E402
from uvms_scenario.assembly import assemble, build_plant  # noqa: E402
from uvms_scenario.scenario import load_scenario  # noqa: E402

# The paper loop is timed REPEATS times in one run: this shared 2-core VM's speed drifts (the same code's
# torque step median moved from 169 to 311 us between two runs minutes apart), so the step keys are the
# median over the repetitions and *_p99_min / *_p99_max give the range.
REPEATS = 3
# A graph node sleeps about this long between its 100 Hz ticks (10 ms period less its own work).
IDLE_S = 0.008
IDLE_LOOP_S = 5.0  # sim s of the after-idle loop: 500 control steps, 4 s of sleep


def _pct(x):
    x = np.asarray(x) * 1e6
    return float(np.median(x)), float(np.percentile(x, 99))


def closed_loop(row_set: str = "paper", seconds: float = 10.0, idle_s: float = 0.0):
    """The paper scenario (dynamic.row_set = row_set) closed around the core for `seconds` of sim time:
    (core, recorded states, kinematic and torque step times: wall s, CPU s of this process). idle_s > 0:
    sleep that long (untimed) before each control step."""
    sc = load_scenario("paper").with_overrides({"dynamic.row_set": row_set})
    asm = assemble(sc)
    plant, core = build_plant(asm), ControllerCore(asm)
    dt = sc.rates.physics_dt
    r_c = int(round(1.0 / (sc.rates.controller_hz * dt)))
    rng = np.random.default_rng(0)
    (_, _), (_, f_d_max) = sc.force.f_d.extrema(0.0, sc.duration)  # f_d is a profile (scenario v2)
    sensor = FTSensor(noise_ratio=0.05, force_scale=f_d_max)
    states, t_kin, t_tq, c_kin, c_tq = [], [], [], [], []
    tau = np.zeros(10)
    n = int(seconds / dt)
    wall, cpu = time.perf_counter, time.process_time
    for k in range(n):
        t = k * dt
        if k % r_c == 0:
            q, z = plant.q.copy(), plant.zeta.copy()
            w_S = sensor.measure(true_wrench_in_sensor(asm.model_true, asm.contact, q, plant.lambda_I), rng)
            if idle_s > 0.0:
                time.sleep(idle_s)
            c0, t0 = cpu(), wall()
            kin = core.kinematic_step(t, q, z, w_S)
            t1, c1 = wall(), cpu()
            res = core.torque_step(t, q, z, w_S, kin.zeta_r, kin.zeta_r_dot)
            t2, c2 = wall(), cpu()
            t_kin.append(t1 - t0)
            t_tq.append(t2 - t1)
            c_kin.append(c1 - c0)
            c_tq.append(c2 - c1)
            tau = res.tau
            states.append((t, q, z, w_S, kin))
        plant.step(tau)
    return core, states, (t_kin, t_tq), (c_kin, c_tq)


def run(n_states: int = 1000, seconds: float = 10.0, repeats: int = REPEATS) -> dict:
    loops = [closed_loop("paper", seconds) for _ in range(repeats)]
    core, states, (t_kin, t_tq), (c_kin, c_tq) = loops[0]
    # each repetition's wall-time percentiles (us): kinematic p50, p99, torque p50, p99
    reps = np.array([[*_pct(k), *_pct(t)] for _, _, (k, t), _ in loops])
    # the prioritized row set (dynamic.row_set: prioritized, 23 rows, derivation note D27), same loop
    _, _, (_, t_tq_prio), (_, c_tq_prio) = closed_loop("prioritized", seconds)
    # the default controller (row set auto: the robust profile's rows, D28-D31), REPEATS times
    default = [closed_loop("auto", seconds) for _ in range(repeats)]
    reps_default = np.array([_pct(t) for _, _, (_, t), _ in default])  # per repetition: p50, p99 (us)
    c_tq_default = np.concatenate([c for _, _, _, (_, c) in default])
    # the same steps after a sleep each, as in the graph (IDLE_S, module docstring)
    _, _, (t_kin_idle, t_tq_idle), _ = closed_loop("paper", IDLE_LOOP_S, idle_s=IDLE_S)
    t_qp, t_naive = [], []
    # QP part (= solve_time_s semantics), OSQP alone, and naive re-creation, on the recorded rows
    dyn = core.dyn
    qp = dyn.qp
    t_osqp = []
    n_res0 = qp.n_resolves
    for t, q, z, w_S, kin in states[:n_states]:
        lam = core.lambda_I_used(q, w_S)
        R = dyn.rows(t, z, lam, kin.zeta_r, kin.zeta_r_dot, dyn.terms(t, q, z))
        t0 = time.perf_counter()
        dyn.solve_rows(R)
        t1 = time.perf_counter()
        t_qp.append(t1 - t0)
        na = np.maximum(np.linalg.norm(R.a, axis=1), 1e-9)
        an, ln = R.a / na[:, None], R.l / na
        ln = np.where(ln < -(1e3 + 10 * np.linalg.norm(R.tau_des)), -np.inf, ln)
        t0 = time.perf_counter()
        qp.solve(R.tau_des, an, ln)
        t_osqp.append(time.perf_counter() - t0)
        # naive: a fresh OSQP object with the same data, every cycle
        A = qp.A.copy()
        A.data[:] = qp.Ax
        qv = np.concatenate([-2.0 * (qp.G.T @ (qp.W * R.tau_des)), qp.q_slack])
        t0 = time.perf_counter()
        p = osqp.OSQP()
        p.setup(qp.P, qv, A, qp.l.copy(), qp.u.copy(), **qp.settings)
        p.solve(raise_error=False)
        t_naive.append(time.perf_counter() - t0)
    n_resolved = qp.n_resolves - n_res0
    k50, k99, s50, s99 = np.median(reps, axis=0).tolist()
    q50, q99 = _pct(t_qp)
    p50, p99 = _pct(t_tq_prio)
    kc50, kc99 = _pct(c_kin)
    sc50, sc99 = _pct(c_tq)
    pc50, pc99 = _pct(c_tq_prio)
    d50, d99 = np.median(reps_default, axis=0).tolist()
    dc50, dc99 = _pct(c_tq_default)
    n50, _ = _pct(t_naive)
    ki50, ki99 = _pct(t_kin_idle)
    ti50, ti99 = _pct(t_tq_idle)
    o50, o99 = _pct(t_osqp)
    # qp_solve_us_*: OSQP update + solve (the "QP update+solve"); qp_checked_us_*: the core's
    # solve_time_s, i.e. that plus a tight re-solve when needed and the post-solve row checks.
    return dict(
        kinematic_step_us_p50=k50,
        kinematic_step_us_p99=k99,
        qp_solve_us_p50=o50,
        qp_solve_us_p99=o99,
        qp_checked_us_p50=q50,
        qp_checked_us_p99=q99,
        torque_step_us_p50=s50,
        torque_step_us_p99=s99,
        kinematic_step_us_p99_min=float(reps[:, 1].min()),
        kinematic_step_us_p99_max=float(reps[:, 1].max()),
        torque_step_us_p99_min=float(reps[:, 3].min()),
        torque_step_us_p99_max=float(reps[:, 3].max()),
        step_timing_repeats=repeats,
        kinematic_step_after_idle_us_p50=ki50,
        kinematic_step_after_idle_us_p99=ki99,
        torque_step_after_idle_us_p50=ti50,
        torque_step_after_idle_us_p99=ti99,
        after_idle_ratio=ti50 / s50,
        idle_s=IDLE_S,
        torque_step_prioritized_us_p50=p50,
        torque_step_prioritized_us_p99=p99,
        torque_step_default_us_p50=d50,
        torque_step_default_us_p99=d99,
        torque_step_default_us_p99_min=float(reps_default[:, 1].min()),
        torque_step_default_us_p99_max=float(reps_default[:, 1].max()),
        torque_step_default_cpu_us_p50=dc50,
        torque_step_default_cpu_us_p99=dc99,
        # the same steps in CPU time of this process (time.process_time): without the time the process
        # waits for a core, so less sensitive to the machine's other load than the wall times above
        kinematic_step_cpu_us_p50=kc50,
        kinematic_step_cpu_us_p99=kc99,
        torque_step_cpu_us_p50=sc50,
        torque_step_cpu_us_p99=sc99,
        torque_step_prioritized_cpu_us_p50=pc50,
        torque_step_prioritized_cpu_us_p99=pc99,
        naive_osqp_ratio=n50 / o50,
        osqp_update_solve_us_p50=o50,
        osqp_update_solve_us_p99=o99,
        naive_osqp_us_p50=n50,
        qp_tight_resolves=n_resolved,
        n_cycles=len(t_tq),
        n_qp=len(t_qp),
    )


if __name__ == "__main__":
    r = run()
    print(f"{'quantity':36s} {'value':>12s}")
    for k, v in r.items():
        print(f"{k:36s} {v:12.1f}" if isinstance(v, float) else f"{k:36s} {v:12d}")
    print(
        "targets: torque_step_us_p99 < 1000 ->",
        "MET" if r["torque_step_us_p99"] < 1000 else "NOT MET",
        "; torque_step_default_us_p99 < 1000 ->",
        "MET" if r["torque_step_default_us_p99"] < 1000 else "NOT MET",
        "; qp_solve_us_p50 < 100 ->",
        "MET" if r["qp_solve_us_p50"] < 100 else "NOT MET",
    )
