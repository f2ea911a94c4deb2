# Per-cycle status of the kinematic CBF layer (paper Section III-B, Lemma 1).
# Published by uvms_cbf_control/kinematic_cbf on /uvms/kinematic_status, one per computed zeta_r.
#
# header.stamp: control time of the tick (sim time when use_sim_time); header.frame_id: "world_ned".
std_msgs/Header header

# header.stamp of the input samples this cycle used (/uvms/odom, /uvms/joint_states, /uvms/wrench),
# so that a recording can be replayed through the core exactly (uvms_bringup regress).
builtin_interfaces/Time odom_stamp
builtin_interfaces/Time joints_stamp
builtin_interfaces/Time wrench_stamp

# Error coordinates, in order: ["f", "y", "z", "o1", "o2", "o3"] (paper eq. eq8).
string[] error_names
# e: [e_f (N); e_y, e_z (m, along the plane's tangent directions in {I}); e_o (3, dimensionless, {I})].
float64[6] e
# e_dot: error rates after the CBF filter (units of e per second).
float64[6] e_dot
# Bounds: -e_lower < e_i < e_upper (paper eq. eq:11; Mlo_i and Mhi_i).
float64[6] e_lower
float64[6] e_upper
# Barrier values b_i = (e_i + Mlo_i)(Mhi_i - e_i) (paper eq. barrier1), raw units (N^2, m^2, 1).
float64[6] b
# Scaled barriers b_i / ((Mlo_i + Mhi_i)/2)^2 in (0, 1] inside the safe set (design.md 3.8).
float64[6] b_scaled
# b_k: log-sum-exp soft minimum of the scaled barriers (paper eq. under approximation).
float64 b_k
# True where the CBF filter changed the nominal error rate of that coordinate (constraint active).
bool[6] active

# Measured normal force f (N) and desired force f_d (N) used for e_f.
float64 f_measured
float64 f_desired
# Estimated deformation chi_hat (m) and the guarded stiffness slope Phi_hat'(chi_hat) (N/m) used.
float64 chi_hat
float64 dphi_hat
# Redundancy-resolution residual || J zeta_r - x_dot_star || (m/s and rad/s mixed, design.md 3.3).
float64 task_residual

# Number of this node's computed cycles before this one (0 = its first): a recording that starts
# later, or misses one, cannot replay the core's internal state (filters, integral, warm start).
uint64 cycle
# Input messages rejected since start (NaN/Inf, wrong size, wrong frame, non-unit quaternion):
# they are never stored or used; the node also logs each kind (throttled).
uint64 rejected_inputs
# True if the inputs of this cycle were finite and fresh; false -> zeta_r held at zero, see message.
bool inputs_ok
string message
# Compute time of this cycle (s).
float64 compute_time
