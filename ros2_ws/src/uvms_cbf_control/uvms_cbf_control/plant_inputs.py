"""Latest plant measurements for a controller node: validated on arrival, checked for staleness on use.

Shell code (rclpy message objects in, numpy out); the checks themselves are msg_conversions'. A bad
message is rejected and counted, never stored, so a controller can only ever compute from the last
good sample; ``snapshot()`` says why the inputs cannot be used (missing, stale) instead of raising.
"""
from typing import NamedTuple

import numpy as np

from uvms_cbf_control import msg_conversions as mc


class Snapshot(NamedTuple):
    """Inputs for one control tick; ``problem`` is '' when they are present and fresh."""
    q: object                # (11,) or None when an input is missing
    zeta: object             # (10,) or None
    wrench_S: object         # (6,) or None
    stamps: dict             # {'odom', 'joints', 'wrench'} -> builtin_interfaces/Time of the samples
    problem: str


class PlantInputs:
    """Holds the newest valid odometry, joint state and F/T wrench with their header stamps (s)."""

    def __init__(self, stale_after_s):
        self.stale_after_s = float(stale_after_s)
        self.vehicle = None        # (stamp_s, p_I, quat_IB, nu_B)
        self.arm = None            # (stamp_s, q_m, qdot_m)
        self.wrench = None         # (stamp_s, wrench_S)
        self.stamps = {}           # 'odom' / 'joints' / 'wrench' -> header.stamp of the stored sample
        self.rejected = {'odom': 0, 'joint_states': 0, 'wrench': 0}
        self.last_error = ''

    def _reject(self, key, exc):
        self.rejected[key] += 1
        self.last_error = f'{key}: {exc}'
        return self.last_error

    def on_odometry(self, msg):
        """Store a valid nav_msgs/Odometry; return an error string if rejected, else ''."""
        try:
            if msg.child_frame_id and msg.child_frame_id != mc.FRAME_BODY:
                raise mc.InputError(f'child_frame_id {msg.child_frame_id!r}, expected {mc.FRAME_BODY!r}')
            self.vehicle = (mc.stamp_to_sec(msg.header.stamp),) + mc.vehicle_from_odometry(msg)
        except mc.InputError as exc:
            return self._reject('odom', exc)
        self.stamps['odom'] = msg.header.stamp
        return ''

    def on_joint_state(self, msg):
        try:
            self.arm = (mc.stamp_to_sec(msg.header.stamp),) + mc.arm_from_joint_state(msg)
        except mc.InputError as exc:
            return self._reject('joint_states', exc)
        self.stamps['joints'] = msg.header.stamp
        return ''

    def on_wrench(self, msg):
        try:
            if msg.header.frame_id and msg.header.frame_id != mc.FRAME_SENSOR:
                raise mc.InputError(f'frame_id {msg.header.frame_id!r}, expected {mc.FRAME_SENSOR!r}')
            self.wrench = (mc.stamp_to_sec(msg.header.stamp), mc.wrench_from_msg(msg))
        except mc.InputError as exc:
            return self._reject('wrench', exc)
        self.stamps['wrench'] = msg.header.stamp
        return ''

    def snapshot(self, now_s):
        """Snapshot of the newest samples; problem == '' when every input is present and no older
        than stale_after_s at sim time now_s."""
        missing = [name for name, v in (('odom', self.vehicle), ('joint_states', self.arm),
                                        ('wrench', self.wrench)) if v is None]
        if missing:
            return Snapshot(None, None, None, {}, f'waiting for {", ".join(missing)}')
        ages = {'odom': now_s - self.vehicle[0], 'joint_states': now_s - self.arm[0],
                'wrench': now_s - self.wrench[0]}
        stale = [f'{k} {a:.3f} s old' for k, a in ages.items() if a > self.stale_after_s]
        q = np.concatenate([self.vehicle[1], self.vehicle[2], self.arm[1]])
        zeta = np.concatenate([self.vehicle[3], self.arm[2]])
        problem = ('stale input: ' + ', '.join(stale)) if stale else ''
        return Snapshot(q, zeta, self.wrench[1], dict(self.stamps), problem)
