"""A synthetic rosbag2 MCAP run with known values, shared by the tests of the analysis (uvms_analysis),
the headless report (uvms_headless) and replay (uvms_bringup).

write_synthetic_bag() builds a rosbag2 MCAP directory with the real message types and values chosen so
that every report value is known by construction (make_series); the tests compute their expectations
independently (plain Python loops), never by calling the analysis code.
"""

from pathlib import Path

import numpy as np
import yaml

from uvms_analysis.bagio import make_typestore
from uvms_scenario.scenario import resolve_scenario_path, scenario_from_dict

T0_SIM_NS = 100 * 10**9  # sim time of the first sample
T0_WALL_NS = 1_700_000_000 * 10**9
DT_NS = 10_000_000  # 100 Hz
M_LO = [0.7, 0.1, 0.1, 0.3, 0.2, 0.2]
M_HI = [0.5, 0.1, 0.1, 0.3, 0.2, 0.2]
RHO = [0.5] * 10


def synthetic_scenario(name="synthetic", **force):
    """The installed paper.yaml as a mapping (a complete scenario file, validated) named `name`, 2 s, with
    force.* replaced by `force`: its f_d = 1 N, force limits [0.2, 1.8] N, bounds M_LO / M_HI and rho are
    the series' (checked here)."""
    raw = yaml.safe_load(Path(resolve_scenario_path("paper")).read_text())
    raw.update(name=name, duration=2.0)
    assert raw["bounds"] == {"M_lo": M_LO, "M_hi": M_HI} and raw["dynamic"]["rho"] == RHO
    assert (raw["force"]["f_d"], raw["force"]["f_min"], raw["force"]["f_max"]) == (1.0, 0.2, 1.8)
    raw["force"].update(force)
    scenario_from_dict(raw)  # validates, or the test set-up is wrong
    return raw


SCENARIO = synthetic_scenario()


def time_msg(ts, ns):
    return ts.types["builtin_interfaces/msg/Time"](sec=int(ns // 10**9), nanosec=int(ns % 10**9))


def header_msg(ts, ns, frame):
    return ts.types["std_msgs/msg/Header"](stamp=time_msg(ts, ns), frame_id=frame)


def make_series(
    n=200,
    gap_after=120,
    gap_cycles=3,
    contact_lost_at=None,
    qp_fail_at=(),
    slack_at=None,
    error_peak=(1, -0.09),
    xi_peak=(7, -0.93),
    force_min=0.40,
    force_max=1.40,
    seed=1,
):
    """Known arrays of one synthetic run (everything the bag will hold)."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    # control cycles: 100 Hz sim-time stamps with a gap of gap_cycles missing cycles after index gap_after
    stamp = T0_SIM_NS + k * DT_NS + np.where(k > gap_after, gap_cycles * DT_NS, 0)
    wall = T0_WALL_NS + (stamp - T0_SIM_NS) + rng.integers(0, 200_000, n)  # wall jitter < 0.2 ms
    wall[150] += 7_000_000  # one late recording: 7 ms
    wall = np.maximum.accumulate(wall)
    latency_ns = 2_000_000 + k * 10_000  # 2 ms .. 3.99 ms
    f = 1.0 + 0.25 * np.sin(k * 0.05)
    f[40] = force_min
    f[90] = force_max
    in_contact = np.ones(n, bool)
    if contact_lost_at is not None:
        in_contact[contact_lost_at] = False
        f[contact_lost_at] = 0.0
    lo, hi = np.array(M_LO), np.array(M_HI)
    e = rng.uniform(-0.5, 0.5, (n, 6)) * np.where(rng.uniform(size=(n, 6)) < 0.5, lo, hi)
    e[60, error_peak[0]] = error_peak[1]
    xi = rng.uniform(-0.5, 0.5, (n, 10))
    xi[70, xi_peak[0]] = xi_peak[1]
    slack = np.zeros((n, 2))
    if slack_at is not None:
        slack[slack_at[0], 1] = slack_at[1]
    qp_ok = np.ones(n, bool)
    qp_ok[list(qp_fail_at)] = False
    solve_time = 1e-6 * (50 + (k % 100))  # 50..149 us
    # the controller's own wrench-publication -> tau-publication latency (ControllerStatus.e2e_latency):
    # 1.0 .. 2.0 ms, a NaN where the middleware gave no source timestamp
    e2e_latency = 1e-3 * (1.0 + (k % 101) / 100.0)
    e2e_latency[5] = np.nan
    compute_time = 1e-6 * (200 + (k % 50))  # the torque cycle's own wall time: 200..249 us
    return dict(
        n=n,
        stamp=stamp,
        wall=wall,
        latency_ns=latency_ns,
        f=f,
        in_contact=in_contact,
        e=e,
        e_lower=np.tile(lo, (n, 1)),
        e_upper=np.tile(hi, (n, 1)),
        xi=xi,
        slack=slack,
        qp_ok=qp_ok,
        solve_time=solve_time,
        e2e_latency=e2e_latency,
        compute_time=compute_time,
    )


def write_synthetic_bag(path, s=None, scenario=SCENARIO, skip_topics=(), namespaces=("/uvms",), **kw):
    """Write a rosbag2 MCAP dir (metadata.yaml, .mcap, scenario.yaml) from make_series() arrays; the
    project topics once under each of ``namespaces`` (as graphs run with run_graph --namespace)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    s = s or make_series(**kw)
    ts = make_typestore()
    T = ts.types
    path = Path(path)
    lo, hi = np.array(M_LO), np.array(M_HI)
    msgs = []  # (log_ns, topic, msg)
    for i in range(s["n"]):
        st, wl = int(s["stamp"][i]), int(s["wall"][i])
        w_log = wl
        tau_log = wl + int(s["latency_ns"][i])
        msgs.append((wl - 1000, "/clock", T["rosgraph_msgs/msg/Clock"](clock=time_msg(ts, st))))
        if i:  # the plant's report: the previous cycle's command acted from its state's time (delay 0)
            prev = int(s["stamp"][i - 1])
            msgs.append(
                (
                    wl - 500,
                    "/uvms/applied_command",
                    T["uvms_msgs/msg/AppliedCommand"](
                        header=header_msg(ts, st, "base_link"),
                        source=0,
                        command_stamp=time_msg(ts, prev),
                        acting_since=time_msg(ts, prev),
                    ),
                )
            )
        msgs.append(
            (
                w_log,
                "/uvms/wrench",
                T["geometry_msgs/msg/WrenchStamped"](
                    header=header_msg(ts, st, "ft_sensor"),
                    wrench=T["geometry_msgs/msg/Wrench"](
                        force=T["geometry_msgs/msg/Vector3"](x=float(s["f"][i]), y=0.0, z=0.0),
                        torque=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                    ),
                ),
            )
        )
        msgs.append(
            (
                wl + 100,
                "/uvms/contact_true",
                T["uvms_msgs/msg/ContactState"](
                    header=header_msg(ts, st, "world"),
                    f=float(s["f"][i]),
                    chi=0.05,
                    in_contact=bool(s["in_contact"][i]),
                    wrench_world=np.array([s["f"][i], 0, 0, 0, 0, 0], float),
                    tool_position_world=np.zeros(3),
                ),
            )
        )
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=0.1 * i, y=0.0, z=1.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        twist = T["geometry_msgs/msg/Twist"](
            linear=T["geometry_msgs/msg/Vector3"](x=0.01, y=0.0, z=0.0),
            angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
        )
        msgs.append(
            (
                wl + 200,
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
                wl + 300,
                "/uvms/joint_states",
                T["sensor_msgs/msg/JointState"](
                    header=header_msg(ts, st, ""),
                    name=[f"joint_{j}" for j in range(1, 5)],
                    position=np.array([0.1, 0.2, 0.3, 0.4]),
                    velocity=np.zeros(4),
                    effort=np.zeros(4),
                ),
            )
        )
        e = s["e"][i]
        b = (e + lo) * (hi - e)
        msgs.append(
            (
                wl + 500,
                "/uvms/kinematic_status",
                T["uvms_msgs/msg/KinematicStatus"](
                    header=header_msg(ts, st, "world"),
                    odom_stamp=time_msg(ts, st),
                    joints_stamp=time_msg(ts, st),
                    wrench_stamp=time_msg(ts, st),
                    error_names=["f", "y", "z", "o1", "o2", "o3"],
                    e=e.copy(),
                    e_dot=np.zeros(6),
                    e_lower=s["e_lower"][i].copy(),
                    e_upper=s["e_upper"][i].copy(),
                    b=b,
                    b_scaled=b / ((lo + hi) / 2) ** 2,
                    b_k=float(np.min(b)),
                    active=np.zeros(6, bool),
                    f_measured=float(s["f"][i]) + 0.01,
                    f_desired=1.0,
                    chi_hat=0.05,
                    dphi_hat=30.0,
                    task_residual=0.0,
                    inputs_ok=True,
                    message="",
                    compute_time=1e-4,
                    rejected_inputs=0,
                    cycle=i,
                    status=0,
                    state_age=0.0,
                    stale_timeout=0.1,
                    certified=True,
                    uncertified=0,
                    force_estimate=float(s["f"][i]) + 0.01,
                    force_bound=0.05,
                ),
            )
        )
        msgs.append(
            (
                tau_log - 100,
                "/uvms/controller_status",
                T["uvms_msgs/msg/ControllerStatus"](
                    header=header_msg(ts, st, "base_link"),
                    e=e.copy(),
                    e_lower=s["e_lower"][i].copy(),
                    e_upper=s["e_upper"][i].copy(),
                    b=b,
                    b_k=float(np.min(b)),
                    b_d=0.1,
                    b_v=0.3,
                    xi=s["xi"][i].copy(),
                    qp_status="solved" if s["qp_ok"][i] else "primal infeasible",
                    qp_ok=bool(s["qp_ok"][i]),
                    degraded_mode=0,
                    prioritized_rows=False,
                    velocity_margin_capped=np.zeros(0, bool),
                    constraint_names=["velocity", "energy"],
                    slack=s["slack"][i].copy(),
                    active=np.zeros(2, bool),
                    residual=0.0,
                    iterations=10,
                    solve_time=float(s["solve_time"][i]),
                    e2e_latency=float(s["e2e_latency"][i]),
                    compute_time=float(s["compute_time"][i]),
                    period=0.01,
                    kinematic_cbf_enabled=True,
                    velocity_cbf_enabled=True,
                    delta_hat=np.zeros(10),
                    disturbance_observer_enabled=False,
                    energy_cbf_enabled=True,
                    inputs_ok=True,
                    message="",
                    rejected_inputs=0,
                    cycle=i,
                    odom_stamp=time_msg(ts, st),
                    joints_stamp=time_msg(ts, st),
                    status=0,
                    state_age=0.0,
                    stale_timeout=0.1,
                    reference_age=0.0,
                    wrench_stamp=time_msg(ts, st),
                    reference_stamp=time_msg(ts, st),
                    certified=True,
                    uncertified=0,
                    force_estimate=float(s["f"][i]) + 0.01,
                    force_bound=0.05,
                    disturbance_bound=np.full(10, 0.1),
                    lead_lo=0.0,
                    lead_hi=0.0,
                    hold=0.01,
                ),
            )
        )
        msgs.append(
            (
                tau_log,
                "/uvms/tau",
                T["uvms_msgs/msg/GeneralizedForce"](
                    header=header_msg(ts, st, "base_link"),
                    dof_names=[f"d{j}" for j in range(10)],
                    tau=np.linspace(0, 1, 10) * i,
                    source_stamp=time_msg(ts, st),
                ),
            )
        )
    msgs.sort(key=lambda m: m[0])
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for log_ns, recorded, msg in msgs:
            if recorded in skip_topics:
                continue
            names = [recorded.replace("/uvms/", f"{ns}/", 1) for ns in namespaces]
            for topic in dict.fromkeys(names):
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, msg.__msgtype__, typestore=ts)
                w.write(conns[topic], log_ns, ts.serialize_cdr(msg, msg.__msgtype__))
    if scenario is not None:
        (path / "scenario.yaml").write_text(yaml.safe_dump(scenario))
    return s
