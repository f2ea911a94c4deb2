"""Publish or receive one sample of every uvms_msgs type, for the two-process round-trip test.

python msg_roundtrip.py pub    # publishes the reference samples until killed
python msg_roundtrip.py sub    # prints one JSON line per received type, exits when all arrived
"""

import json
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

from uvms_msgs.msg import (
    ContactState,
    ControllerStatus,
    GeneralizedForce,
    KinematicStatus,
    ReferenceVelocity,
    SimStatus,
)

DOFS = [
    "surge",
    "sway",
    "heave",
    "roll_rate",
    "pitch_rate",
    "yaw_rate",
    "joint_1",
    "joint_2",
    "joint_3",
    "joint_4",
]


def reference_samples():
    """One message of each type with distinct, non-trivial values in every field."""
    rv = ReferenceVelocity()
    rv.header.stamp.sec, rv.header.stamp.nanosec, rv.header.frame_id = 12, 345, "base_link_frd"
    rv.dof_names = DOFS
    rv.zeta_r = [0.1 * i - 0.3 for i in range(10)]
    rv.zeta_r_dot = [-0.01 * i for i in range(10)]
    rv.x_dot_star = [1.5, -2.5, 3.25, 0.125, -0.0625, 7.0]

    gf = GeneralizedForce()
    gf.header.stamp.sec, gf.header.frame_id = 99, "base_link_frd"
    gf.dof_names = DOFS
    gf.tau = [float(i) ** 1.5 for i in range(10)]
    gf.source_stamp.sec, gf.source_stamp.nanosec = 98, 990000000

    ks = KinematicStatus()
    ks.header.stamp.nanosec, ks.header.frame_id = 777, "world_ned"
    ks.odom_stamp.sec, ks.joints_stamp.sec, ks.wrench_stamp.nanosec = 11, 12, 13
    ks.error_names = ["f", "y", "z", "o1", "o2", "o3"]
    ks.e = [-0.55, 0.01, -0.02, 0.03, -0.04, 0.05]
    ks.e_dot = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    ks.e_lower = [0.7, 0.1, 0.1, 0.3, 0.2, 0.2]
    ks.e_upper = [0.5, 0.1, 0.1, 0.3, 0.2, 0.2]
    ks.b = [0.0165, 0.0099, 0.0096, 0.0891, 0.0384, 0.0375]
    ks.b_scaled = [0.1, 0.99, 0.96, 0.99, 0.96, 0.94]
    ks.b_k = 0.0625
    ks.active = [True, False, True, False, False, True]
    ks.f_measured, ks.f_desired, ks.chi_hat, ks.dphi_hat = 0.45, 1.0, 0.0387, 23.2
    ks.task_residual, ks.inputs_ok, ks.message, ks.compute_time = 1e-9, True, "ok", 2.5e-4
    ks.rejected_inputs, ks.cycle = 31, 4096

    cs = ControllerStatus()
    cs.header.stamp.sec, cs.header.frame_id = 3, "base_link_frd"
    cs.odom_stamp.sec, cs.joints_stamp.nanosec, cs.wrench_stamp.sec = 21, 22, 23
    cs.reference_stamp.sec, cs.reference_stamp.nanosec = 24, 25
    cs.e = ks.e
    cs.e_lower, cs.e_upper, cs.b = ks.e_lower, ks.e_upper, ks.b
    cs.b_k, cs.b_d, cs.b_v = 0.0625, 0.031, 0.48
    cs.xi = [0.01 * i for i in range(10)]
    cs.qp_status, cs.qp_ok = "solved", True
    cs.constraint_names = ["velocity_cbf", "energy_cbf"]
    cs.slack = [0.0, 1e-3]
    cs.active = [False, True]
    cs.residual, cs.iterations = 2e-9, 25
    cs.solve_time, cs.compute_time, cs.period = 4e-5, 3e-4, 0.01
    cs.kinematic_cbf_enabled, cs.velocity_cbf_enabled, cs.energy_cbf_enabled = True, False, True
    cs.inputs_ok, cs.message, cs.rejected_inputs = False, "stale wrench", 2**40 + 5
    cs.cycle = 77
    cst = ContactState()
    cst.header.stamp.sec, cst.header.frame_id = 5, "world_ned"
    cst.f, cst.chi, cst.in_contact = 0.45, 0.0387, True
    cst.wrench_world = [0.45, 0.01, -0.02, 0.001, -0.002, 0.003]
    cst.tool_position_world = [0.0387, 0.25, -0.5]

    ss = SimStatus()
    ss.header.stamp.sec, ss.header.frame_id = 6, "world_ned"
    ss.real_time_factor, ss.real_time_factor_target = 0.998, 1.0
    ss.steps, ss.physics_dt, ss.tau_age = 123456, 0.001, 0.25
    ss.safe_command_active, ss.rejected_tau, ss.message = True, 7, "tau timeout"
    return {
        "/roundtrip/contact_state": cst,
        "/roundtrip/sim_status": ss,
        "/roundtrip/reference_velocity": rv,
        "/roundtrip/generalized_force": gf,
        "/roundtrip/kinematic_status": ks,
        "/roundtrip/controller_status": cs,
    }


def to_plain(msg):
    """Message -> nested plain Python (lists, numbers, strings, bools) for comparison."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: to_plain(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or hasattr(msg, "tolist"):
        return [to_plain(v) for v in (msg.tolist() if hasattr(msg, "tolist") else msg)]
    if hasattr(msg, "typecode"):  # array.array
        return list(msg)
    return msg


def main(mode):
    rclpy.init()
    node = rclpy.create_node(f"roundtrip_{mode}")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    samples = reference_samples()
    if mode == "pub":
        pubs = {topic: node.create_publisher(type(m), topic, qos) for topic, m in samples.items()}
        try:
            while rclpy.ok():
                for topic, msg in samples.items():
                    pubs[topic].publish(msg)
                rclpy.spin_once(node, timeout_sec=0.05)
        except KeyboardInterrupt:
            pass
    else:
        received = {}

        def make_cb(topic):
            def cb(msg):
                if topic not in received:
                    received[topic] = to_plain(msg)
                    print(
                        json.dumps({"topic": topic, "type": type(msg).__name__, "fields": received[topic]}),
                        flush=True,
                    )

            return cb

        subscriptions = [  # noqa: F841 - kept alive until the end of the check
            node.create_subscription(type(m), topic, make_cb(topic), qos) for topic, m in samples.items()
        ]
        deadline = time.monotonic() + 30.0
        while len(received) < len(samples) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main(sys.argv[1])
