# Safe reference velocity from the kinematic CBF layer (paper eq. (20) and Lemma 1).
# Published by uvms_cbf_control/kinematic_cbf on /uvms/zeta_r.
#
# header.stamp: control time of the kinematic tick that computed it (sim time when use_sim_time);
# the input samples it used are named in the matching /uvms/kinematic_status.
# header.frame_id: "base_link_frd" (vehicle body frame {B}, in which the first six entries of zeta_r are expressed).
std_msgs/Header header

# Names of the n = 10 generalized velocity coordinates, in order:
# surge, sway, heave (m/s, body frame {B}); roll_rate, pitch_rate, yaw_rate (rad/s, {B});
# then arm joint rates (rad/s), e.g. joint_1 ... joint_4.
string[] dof_names

# zeta_r: configuration-space reference velocity [nu_r_B (6); qdot_r (4)], units as in dof_names.
float64[] zeta_r
# zeta_r_dot: time derivative of zeta_r (m/s^2, rad/s^2), used by the velocity CBF (derivation note D7).
float64[] zeta_r_dot

# x_dot_star: safe task-space velocity of the end-effector in the inertial frame {I} ("world_ned"):
# [linear m/s (3); angular rad/s (3)], output of the kinematic CBF filter (paper eqs. (18)-(19)).
float64[6] x_dot_star
