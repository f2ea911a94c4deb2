# Per-cycle status of the 100 Hz dynamic CBF torque layer (paper Theorem 1, derivation note D7, D9, D13).
# Published by uvms_cbf_control/dynamic_cbf on /uvms/controller_status, one per control cycle.
#
# header.stamp: control time of the cycle (sim time when use_sim_time); header.frame_id: "base_link_frd".
std_msgs/Header header

# header.stamp of the inputs this cycle used: /uvms/odom, /uvms/joint_states, /uvms/wrench and the
# /uvms/zeta_r message (its header.stamp = the kinematic tick that computed it).
builtin_interfaces/Time odom_stamp
builtin_interfaces/Time joints_stamp
builtin_interfaces/Time wrench_stamp
builtin_interfaces/Time reference_stamp

# Errors e (paper eq. (8), order f, y, z, o1, o2, o3) and their bounds -e_lower < e < e_upper,
# as seen by this cycle (copied from the kinematic layer's latest output). Units as in KinematicStatus.
float64[6] e
float64[6] e_lower
float64[6] e_upper

# Barrier values: b (raw b_i, paper eq. (15)), b_k (soft-min of scaled b_i), b_d (energy barrier,
# paper eq. (30), J), b_v (velocity barrier 1/2 (1 - ||xi||^2), paper eq. (24)).
float64[6] b
float64 b_k
float64 b_d
float64 b_v
# xi = rho^-1 (zeta - zeta_r), normalized velocity error (dimensionless), n entries (as delta_hat).
float64[] xi

# Degraded mode of this cycle (uvms_cbf_control.status.DegradedMode; values equal, checked by a test;
# derivation note D27). Rows are relaxed lowest priority first, so a mode implies the lower ones.
#   DEGRADED_NONE=0: every row held with its full robust margin
uint8 DEGRADED_NONE=0
#   DEGRADED_VELOCITY_MARGIN=1: a velocity row's robust margin was capped (see velocity_margin_capped)
uint8 DEGRADED_VELOCITY_MARGIN=1
#   DEGRADED_ORIENTATION=2: an orientation energy row needed slack
uint8 DEGRADED_ORIENTATION=2
#   DEGRADED_POSITION=3: a position energy row needed slack
uint8 DEGRADED_POSITION=3
#   DEGRADED_FORCE=4: the force energy row (contact, f_min, f_max) needed slack
uint8 DEGRADED_FORCE=4
#   DEGRADED_VELOCITY=5: a velocity row (per-DOF acceleration bound) needed slack; relaxed last
uint8 DEGRADED_VELOCITY=5
uint8 degraded_mode
# Row set (dynamic.row_set): false = the paper's two rows, true = the prioritized rows (D27), and for
# the prioritized rows the DOFs (order of xi) whose robust velocity margin was capped this cycle.
bool prioritized_rows
bool[] velocity_margin_capped

# QP: OSQP status string (e.g. "solved"), true if tau is the QP's solution (false -> fallback used).
string qp_status
bool qp_ok
# Slack of each CBF row, in row order of constraint_names (non-zero means the guarantee was lost).
string[] constraint_names
float64[] slack
# True for each row of constraint_names that is active (tight) at the solution.
bool[] active
# Largest violation of any row by the returned tau (>= 0; 0 when every row holds).
float64 residual
int32 iterations
# OSQP update + solve wall time (s), whole torque step wall time (s), period since last cycle (s).
float64 solve_time
float64 compute_time
float64 period
# End-to-end latency (wall s): from the publication of the /uvms/wrench sample this cycle used (its DDS
# source timestamp, taken by the simulator's middleware) to the publication of this cycle's tau (this
# node's system clock just before publishing). Both on one system clock and causal: never negative.
# NaN if the middleware gave no source timestamp.
float64 e2e_latency

# Disturbance estimate delta_hat (n,) of the momentum observer (N, N m; zeros when it is off), one per
# generalised velocity in the order of /uvms/tau's dof_names (n = 6 + the arm's joints; variable-length
# so that any vehicle-manipulator fits), and whether it is on (dynamic.disturbance_observer, D26).
float64[] delta_hat
bool disturbance_observer_enabled

# Which layers are switched on (ablation switches).
bool kinematic_cbf_enabled
bool velocity_cbf_enabled
bool energy_cbf_enabled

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
# Age of the /uvms/zeta_r sample used (s of sim time, at header.stamp).
float64 reference_age
# True if all inputs of this cycle were finite, well-sized and fresh; otherwise message says which.
bool inputs_ok
string message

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
# Robust rows: the box hull of the disturbance error set the rows assumed for the next period (N, N m;
# order of xi; derivation note D30), empty otherwise.
float64[] disturbance_bound

# The free-running graph's timing of this cycle (robust profile, derivation note D32; NaN in the synchronous
# lockstep graph and for the paper profile): the bounds of the lag from the state's time to this command's
# application (the state's age + the measured actuation delay's bounds, s) the prediction and the rows
# took, and the longest hold of the command the rows were certified for (s).
float64 lead_lo
float64 lead_hi
float64 hold
