# Generalized force tau (paper eq. (7)), dual to the generalized velocity zeta.
# Published by uvms_cbf_control/dynamic_cbf on /uvms/tau at 100 Hz; consumed by uvms_sim/simulator.
#
# header.stamp: control time of the cycle that computed tau (sim time when use_sim_time).
# header.frame_id: "base_link_frd" (vehicle body frame {B}, in which the body wrench is expressed).
std_msgs/Header header

# Names of the n = 10 coordinates of tau, in order: force_x, force_y, force_z (N, {B});
# torque_x, torque_y, torque_z (N m, {B}, about the body origin); joint_1 ... joint_4 efforts (N m).
string[] dof_names

# tau: [F_B (3) N; M_B (3) N m; arm joint efforts (4) N m].
float64[] tau

# header.stamp of the newest F/T wrench sample (/uvms/wrench) this tau was computed from; lets the
# end-to-end latency wrench sample -> tau be measured from a recording.
builtin_interfaces/Time source_stamp
