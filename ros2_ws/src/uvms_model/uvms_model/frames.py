"""Names of the model's frames and joints: the one definition the URDF, the messages and the transforms use.

Conventions (docs/core-api.md, REP 103 / REP 105 with the marine suffixes): {I} = ``world_ned`` (z down,
Fossen), {B} = ``base_link_frd`` (x forward, y right, z down), fixed child of ``base_link`` (x forward,
y left, z up: REP 103 body frame); ``world`` (ENU, z up) is the parent of ``world_ned`` for viewers that
assume z up; {E} = ``tool`` (tool tip), {S} = ``ft_sensor``.
"""

import numpy as np

FRAME_WORLD_ENU = "world"  # ENU (x east, y north, z up): display frame of RViz / Foxglove
FRAME_WORLD = "world_ned"  # inertial frame {I}, z down (Fossen / NED)
FRAME_BASE_FLU = "base_link"  # vehicle body, REP 103 (x forward, y left, z up): the URDF's root link
FRAME_BODY = "base_link_frd"  # vehicle body frame {B}: x forward, y right, z down
FRAME_ARM_BASE = "arm_base"  # the arm's base housing (vendor base frame at the mount)
FRAME_SENSOR = "ft_sensor"  # force/torque sensor frame {S}
FRAME_TOOL = "tool"  # end-effector frame {E}


def joint_names(n: int) -> tuple:
    """The names of n arm joints, q_m[0..n-1]: joint_1 .. joint_n."""
    return tuple(f"joint_{k + 1}" for k in range(n))


JOINT_NAMES = joint_names(4)  # the default robot's arm joints, q_m[0..3]: joint_1 .. joint_4

# Fixed rotations between the conventions (both are their own inverse: a half turn about x, and the
# ENU <-> NED axis swap)
R_FLU_FRD = np.diag([1.0, -1.0, -1.0])  # base_link_frd axes in base_link
R_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # world_ned axes in world
R_FLU_FRD.setflags(write=False)
R_ENU_NED.setflags(write=False)
