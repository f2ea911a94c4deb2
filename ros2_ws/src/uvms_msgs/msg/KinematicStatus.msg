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

# Error coordinates, in order: ["f", "y", "z", "o1", "o2", "o3"] (paper eq. (8)).
string[] error_names
# e: [e_f (N); e_y, e_z (m, along the plane's tangent directions in {I}); e_o (3, dimensionless, {I})].
float64[6] e
# e_dot: error rates after the CBF filter (units of e per second).
float64[6] e_dot
# Bounds: -e_lower < e_i < e_upper (paper eq. (11); Mlo_i and Mhi_i).
float64[6] e_lower
float64[6] e_upper
# Barrier values b_i = (e_i + Mlo_i)(Mhi_i - e_i) (paper eq. (15)), raw units (N^2, m^2, 1).
float64[6] b
# Scaled barriers b_i / ((Mlo_i + Mhi_i)/2)^2 in (0, 1] inside the safe set (derivation note D10).
float64[6] b_scaled
# b_k: log-sum-exp soft minimum of the scaled barriers (paper eq. (28)).
float64 b_k
# True where the CBF filter changed the nominal error rate of that coordinate (constraint active).
bool[6] active

# Measured normal force f (N) and desired force f_d (N) used for e_f.
float64 f_measured
float64 f_desired
# Estimated deformation chi_hat (m) and the guarded stiffness slope Phi_hat'(chi_hat) (N/m) used.
float64 chi_hat
float64 dphi_hat
# Redundancy-resolution residual || J zeta_r - x_dot_star || (m/s and rad/s mixed, derivation note D6).
float64 task_residual

# Number of this node's computed cycles before this one (0 = its first): a recording that starts
# later, or misses one, cannot replay the core's internal state (filters, integral, warm start).
uint64 cycle
# Input messages rejected since start (NaN/Inf, wrong size, wrong frame, non-unit quaternion):
# they are never stored or used; the node also logs each kind (throttled).
uint64 rejected_inputs
# Decision of this cycle (uvms_cbf_control.status.ControlStatus; values equal, checked by a test):
#   STATUS_OK=0: computed from fresh inputs; every CBF row held without slack
uint8 STATUS_OK=0
#   STATUS_QP_RELAXED=1: QP solved, a CBF row needed slack (its guarantee is not kept)
uint8 STATUS_QP_RELAXED=1
#   STATUS_STALE_STATE=2: a state sample older than stale_timeout: previous output held
uint8 STATUS_STALE_STATE=2
#   STATUS_STALE_REFERENCE=3: zeta_r older than stale_timeout + one kinematic period: tracking zeta_r = 0
uint8 STATUS_STALE_REFERENCE=3
#   STATUS_NONFINITE_INPUT=4: a non-finite input reached the core: previous output held
uint8 STATUS_NONFINITE_INPUT=4
#   STATUS_QP_FAILED=5: no checked QP solution: documented fallback tau
uint8 STATUS_QP_FAILED=5
#   STATUS_MODEL_ERROR=6: the model could not be evaluated: previous tau held
uint8 STATUS_MODEL_ERROR=6
#   STATUS_DELAYED=7: the state or the command's application later than the design's max_delay, or a
#   missed deadline: the damping fallback (torque layer, derivation note D32)
uint8 STATUS_DELAYED=7
uint8 status
# Age (s of sim time, at header.stamp) of the oldest of the odom / joint_states / wrench samples used,
# and the node's stale_timeout parameter the core compared it with.
float64 state_age
float64 stale_timeout
# True if the inputs of this cycle were finite and fresh; false -> zeta_r held at zero, see message.
bool inputs_ok
string message
# Compute time of this cycle (s).
float64 compute_time

# Certificate of this cycle (derivation note D28): certified = every stated condition of this layer held;
# uncertified = the flags of those that did not (values equal uvms_cbf_control.status.Uncertified, checked
# by a test). A cycle of the paper profile carries UNCERTIFIED_NOT_ROBUST.
#   UNCERTIFIED_SLACK=1: a CBF row needed slack
uint32 UNCERTIFIED_SLACK=1
#   UNCERTIFIED_QP_FAILED=2: no checked QP solution (fallback)
uint32 UNCERTIFIED_QP_FAILED=2
#   UNCERTIFIED_INPUTS=4: stale, non-finite or rejected inputs, or the model could not be evaluated
uint32 UNCERTIFIED_INPUTS=4
#   UNCERTIFIED_MARGIN=8: a robust velocity margin did not fit its interval (capped)
uint32 UNCERTIFIED_MARGIN=8
#   UNCERTIFIED_DISTURBANCE=16: the last period's disturbance left the set the rows assumed
uint32 UNCERTIFIED_DISTURBANCE=16
#   UNCERTIFIED_FORCE_ESTIMATE=32: the F/T measurement contradicts the force estimate's assumptions
uint32 UNCERTIFIED_FORCE_ESTIMATE=32
#   UNCERTIFIED_STIFFNESS=64: the force seen through the kinematics is not in k_range
uint32 UNCERTIFIED_STIFFNESS=64
#   UNCERTIFIED_BARRIER=128: outside the certified set (a task barrier <= 0 on the tightened bounds)
uint32 UNCERTIFIED_BARRIER=128
#   UNCERTIFIED_DELAY=256: an input older than the delay the rows were designed for, or a missed deadline
uint32 UNCERTIFIED_DELAY=256
#   UNCERTIFIED_NOT_ROBUST=512: the paper profile (its rows take no force or disturbance bound)
uint32 UNCERTIFIED_NOT_ROBUST=512
bool certified
uint32 uncertified
# The normal contact force the layer used (N; robust: the estimate of derivation note D29) and its stated
# error bound (N; NaN for the paper profile, which uses the raw measurement).
float64 force_estimate
float64 force_bound
