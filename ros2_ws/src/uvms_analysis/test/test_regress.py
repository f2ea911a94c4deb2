"""regress on a bag recorded from a short headless closed loop of the real controller core.

The test bag is written the way the nodes publish (zeta_r, kinematic_status, tau and controller_status
stamped with the tick time, the statuses naming the odom / joint_states / wrench / zeta_r samples used,
source_stamp = wrench stamp). Re-running a fresh core over it must reproduce zeta_r and tau
    (deterministic core);
perturbing one recorded value by a known amount must be reported exactly, at the right cycle and DOF.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic_bag import header_msg, time_msg  # noqa: E402

import uvms_cbf_control.core  # noqa: E402,F401  (required: regress re-runs the core)
import uvms_model.model  # noqa: E402,F401
from uvms_analysis import regress  # noqa: E402
from uvms_analysis.bagio import make_typestore  # noqa: E402
from uvms_scenario.scenario import resolve_scenario_path  # noqa: E402

SCENARIO = Path(resolve_scenario_path("paper"))
N_CYCLES = 25


def record_closed_loop(path, n_cycles=N_CYCLES, perturb_tau=None, perturb_zeta_r=None, drop_first=0):
    """Run plant + core for n_cycles control periods and write the bag; returns the recorded arrays."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from uvms_cbf_control.core import ControllerCore
    from uvms_model.sensor import true_wrench_in_sensor
    from uvms_scenario.assembly import assemble, build_plant
    from uvms_scenario.scenario import load_scenario

    sc = load_scenario(str(SCENARIO))
    asm = assemble(sc)
    plant, core = build_plant(asm), ControllerCore(asm)
    sub = int(round(1.0 / (sc.rates.controller_hz * sc.rates.physics_dt)))
    ts = make_typestore()
    T = ts.types
    V3 = T["geometry_msgs/msg/Vector3"]
    msgs, rec_tau, rec_zr = [], [], []
    wall0 = 1_700_000_000 * 10**9
    t_off_ns = 5 * 10**9  # sim time starts at 5 s so that stamps are not all zero
    for c in range(n_cycles):
        t = plant.t
        st = t_off_ns + int(round(t * 1e9))
        wl = wall0 + st
        q, zeta = plant.q.copy(), plant.zeta.copy()
        w = true_wrench_in_sensor(asm.model_true, asm.contact, q, plant.lambda_I)
        msgs.append((wl, "/clock", T["rosgraph_msgs/msg/Clock"](clock=time_msg(ts, st))))
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=q[0], y=q[1], z=q[2]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=q[3], y=q[4], z=q[5], w=q[6]),
        )
        twist = T["geometry_msgs/msg/Twist"](
            linear=V3(x=zeta[0], y=zeta[1], z=zeta[2]), angular=V3(x=zeta[3], y=zeta[4], z=zeta[5])
        )
        msgs.append(
            (
                wl + 10,
                "/uvms/odom",
                T["nav_msgs/msg/Odometry"](
                    header=header_msg(ts, st, "world"),
                    child_frame_id="base_link",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
                ),
            )
        )
        msgs.append(
            (
                wl + 20,
                "/uvms/joint_states",
                T["sensor_msgs/msg/JointState"](
                    header=header_msg(ts, st, ""),
                    name=["joint_1", "joint_2", "joint_3", "joint_4"],
                    position=q[7:11].copy(),
                    velocity=zeta[6:10].copy(),
                    effort=np.zeros(4),
                ),
            )
        )
        msgs.append(
            (
                wl + 30,
                "/uvms/wrench",
                T["geometry_msgs/msg/WrenchStamped"](
                    header=header_msg(ts, st, "ft_sensor"),
                    wrench=T["geometry_msgs/msg/Wrench"](
                        force=V3(x=w[0], y=w[1], z=w[2]), torque=V3(x=w[3], y=w[4], z=w[5])
                    ),
                ),
            )
        )
        # controller nodes use sim time = /clock = st
        kin = core.kinematic_step(st * 1e-9, q, zeta, w)
        zr = np.asarray(kin.zeta_r, float).copy()
        rec_zr.append(zr.copy())
        if perturb_zeta_r and perturb_zeta_r[0] == c:
            zr[perturb_zeta_r[1]] += perturb_zeta_r[2]
        msgs.append(
            (
                wl + 1_000_000,
                "/uvms/zeta_r",
                T["uvms_msgs/msg/ReferenceVelocity"](
                    header=header_msg(ts, st, "base_link"),
                    dof_names=[f"d{j}" for j in range(10)],
                    zeta_r=zr,
                    zeta_r_dot=np.asarray(kin.zeta_r_dot, float).copy(),
                    x_dot_star=np.asarray(kin.x_dot_star_I, float),
                ),
            )
        )
        msgs.append(
            (
                wl + 1_000_100,
                "/uvms/kinematic_status",
                T["uvms_msgs/msg/KinematicStatus"](
                    header=header_msg(ts, st, "world"),
                    odom_stamp=time_msg(ts, st),
                    joints_stamp=time_msg(ts, st),
                    wrench_stamp=time_msg(ts, st),
                    error_names=["f", "y", "z", "o1", "o2", "o3"],
                    e=np.asarray(kin.e, float),
                    e_dot=np.zeros(6),
                    e_lower=sc.M_lo.copy(),
                    e_upper=sc.M_hi.copy(),
                    b=np.asarray(kin.b, float),
                    b_scaled=np.zeros(6),
                    b_k=0.0,
                    active=np.zeros(6, bool),
                    f_measured=float(kin.f_used),
                    f_desired=1.0,
                    chi_hat=0.0,
                    dphi_hat=float(kin.dphi_hat),
                    task_residual=float(kin.residual),
                    inputs_ok=True,
                    message="",
                    compute_time=0.0,
                    rejected_inputs=0,
                    cycle=c,
                    status=int(kin.status),
                    state_age=0.0,
                    stale_timeout=0.1,
                    certified=not kin.uncertified,
                    uncertified=int(kin.uncertified),
                    force_estimate=float(kin.f_used),
                    force_bound=float(kin.force_bound),
                ),
            )
        )
        res = core.torque_step(st * 1e-9, q, zeta, w, zr, kin.zeta_r_dot)
        tau = np.asarray(res.tau, float).copy()
        rec_tau.append(tau.copy())
        if perturb_tau and perturb_tau[0] == c:
            tau[perturb_tau[1]] += perturb_tau[2]
        msgs.append(
            (
                wl + 2_000_000,
                "/uvms/tau",
                T["uvms_msgs/msg/GeneralizedForce"](
                    header=header_msg(ts, st, "base_link"),
                    dof_names=[f"d{j}" for j in range(10)],
                    tau=tau,
                    source_stamp=time_msg(ts, st),
                ),
            )
        )
        msgs.append(
            (
                wl + 2_000_100,
                "/uvms/controller_status",
                T["uvms_msgs/msg/ControllerStatus"](
                    header=header_msg(ts, st, "base_link"),
                    e=np.asarray(res.e, float),
                    e_lower=sc.M_lo.copy(),
                    e_upper=sc.M_hi.copy(),
                    b=np.zeros(6),
                    b_k=0.0,
                    b_d=0.0,
                    b_v=0.0,
                    xi=np.nan_to_num(res.xi),
                    qp_status=res.qp_status,
                    qp_ok=bool(res.ok),
                    status=int(res.status),
                    state_age=0.0,
                    stale_timeout=0.1,
                    reference_age=0.0,
                    degraded_mode=int(res.degraded),
                    prioritized_rows=False,
                    velocity_margin_capped=np.zeros(0, bool),
                    constraint_names=["velocity_cbf", "energy_cbf"],
                    slack=np.nan_to_num(np.asarray(res.slack, float)),
                    active=np.zeros(2, bool),
                    residual=0.0,
                    iterations=int(res.iterations),
                    solve_time=float(res.solve_time_s),
                    compute_time=0.0,
                    period=0.01,
                    e2e_latency=0.002,
                    kinematic_cbf_enabled=True,
                    velocity_cbf_enabled=True,
                    delta_hat=np.zeros(10),
                    disturbance_observer_enabled=False,
                    energy_cbf_enabled=True,
                    inputs_ok=True,
                    message="",
                    rejected_inputs=0,
                    cycle=c,
                    odom_stamp=time_msg(ts, st),
                    joints_stamp=time_msg(ts, st),
                    wrench_stamp=time_msg(ts, st),
                    reference_stamp=time_msg(ts, st),
                    certified=res.certified,
                    uncertified=int(res.uncertified),
                    force_estimate=float(res.force_estimate),
                    force_bound=float(res.force_bound),
                    disturbance_bound=np.zeros(0) if res.disturbance_bound is None else res.disturbance_bound,
                    lead_lo=0.0,
                    lead_hi=0.0,
                    hold=0.01,
                ),
            )
        )
        for _ in range(sub):
            plant.step(res.tau)
    first_log = wall0 + t_off_ns + int(round(drop_first * sub * sc.rates.physics_dt * 1e9))
    msgs = [m for m in msgs if m[0] >= first_log]  # a recording that starts late
    msgs.sort(key=lambda m: m[0])
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as wr:
        conns = {}
        for log_ns, topic, msg in msgs:
            if topic not in conns:
                conns[topic] = wr.add_connection(topic, msg.__msgtype__, typestore=ts)
            wr.write(conns[topic], log_ns, ts.serialize_cdr(msg, msg.__msgtype__))
    (Path(path) / "scenario.yaml").write_text(SCENARIO.read_text())
    return np.array(rec_tau), np.array(rec_zr)


def test_regress_reproduces_recording(tmp_path, capsys):
    p = tmp_path / "run"
    rec_tau, _ = record_closed_loop(p)
    assert np.max(np.abs(rec_tau)) > 1e-3  # the loop actually commanded something
    out_json = tmp_path / "r.json"
    assert regress.main([str(p), "--json", str(out_json)]) == 0
    rep = json.loads(out_json.read_text())
    assert rep["tau"]["cycles"] == N_CYCLES and rep["zeta_r"]["cycles"] == N_CYCLES
    assert rep["tau"]["skipped"] == 0 and rep["zeta_r"]["skipped"] == 0
    assert rep["max_abs_tau_diff"] <= 1e-9
    assert rep["max_abs_zeta_r_diff"] <= 1e-12
    assert "tau" in capsys.readouterr().out


def test_regress_reports_known_perturbation(tmp_path):
    p = tmp_path / "run"
    record_closed_loop(p, perturb_tau=(7, 3, 0.5))
    assert regress.main([str(p), "--quiet"]) == 3
    from uvms_analysis.bagio import open_bag

    with open_bag(p) as bag:
        rep = regress.run_regression(bag)
    assert rep["max_abs_tau_diff"] == pytest.approx(0.5, abs=1e-9)
    assert rep["tau"]["worst_cycle"] == 7
    assert rep["tau"]["worst_t_s"] == pytest.approx(0.07, abs=1e-9)
    assert max(rep["tau"]["max_abs_diff_per_dof"], key=rep["tau"]["max_abs_diff_per_dof"].get) == "torque_x"
    assert rep["max_abs_zeta_r_diff"] <= 1e-12  # the kinematic layer is untouched


def test_regress_zeta_r_perturbation_isolated(tmp_path):
    """A recorded zeta_r differing at cycle 4 shows in zeta_r only: tau is re-run on the recorded zeta_r."""
    p = tmp_path / "run"
    record_closed_loop(p, n_cycles=10, perturb_zeta_r=(4, 6, 0.01))
    with regress.open_bag(p, required=regress.REQUIRED_TOPICS) as bag:
        rep = regress.run_regression(bag)
    assert rep["max_abs_zeta_r_diff"] == pytest.approx(0.01, abs=1e-9)
    assert rep["zeta_r"]["worst_cycle"] == 4
    assert rep["max_abs_tau_diff"] <= 1e-9


def test_regress_warns_when_the_recording_starts_mid_run(tmp_path):
    """Started after the nodes: the core's state at the first recorded cycle is unknown; say so."""
    p = tmp_path / "run"
    record_closed_loop(p, n_cycles=12, drop_first=5)
    with regress.open_bag(p, required=regress.REQUIRED_TOPICS) as bag:
        rep = regress.run_regression(bag)
    assert any("starts at the node's cycle 5" in w for w in rep["warnings"]), rep["warnings"]
    p2 = tmp_path / "full"
    record_closed_loop(p2, n_cycles=12)
    with regress.open_bag(p2, required=regress.REQUIRED_TOPICS) as bag:
        assert regress.run_regression(bag)["warnings"] == []


def test_regress_errors(tmp_path, capsys):
    assert regress.main([str(tmp_path / "nope")]) == 1
    assert "no such file" in capsys.readouterr().err
    from synthetic_bag import write_synthetic_bag

    p = tmp_path / "synthetic"
    write_synthetic_bag(p, skip_topics=("/uvms/zeta_r",))
    assert regress.main([str(p)]) == 1
    assert "/uvms/zeta_r" in capsys.readouterr().err
    assert regress.main([str(p), "--max-cycles", "0"]) == 2  # bad usage: one line, as every tool
    assert capsys.readouterr().err == "regress: error: --max-cycles must be >= 1\n"


def test_pure_helpers():
    d = regress.diff_summary(
        [[0.0, 1.0], [2.0, 3.5]], [[0.0, 1.0], [2.0, 3.0]], np.array([0.0, 0.5]), ["a", "b"]
    )
    assert (
        d["max_abs_diff"] == 0.5
        and d["worst_cycle"] == 1
        and d["max_abs_diff_per_dof"] == {"a": 0.0, "b": 0.5}
    )


def test_invalid_scenario_is_one_line_and_exit_2(tmp_path, capsys):
    p = tmp_path / "run"
    record_closed_loop(p, n_cycles=5)
    (p / "scenario.yaml").write_text((p / "scenario.yaml").read_text().replace("  gamma: 0.5", "  gama: 0.5"))
    assert regress.main([str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "scenario.yaml:" in err and "did you mean 'kinematic.gamma'" in err
