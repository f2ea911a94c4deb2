# Ground truth of the end-effector / plane contact, noise-free, from the simulator (for analysis only;
# controllers use the noisy /uvms/wrench). Published by uvms_sim/simulator on /uvms/contact_true.
#
# header.stamp: sim time of the physics step; header.frame_id: "world_ned" (inertial frame {I}).
std_msgs/Header header

# Normal force f = Phi(chi) exerted by the end-effector on the plane (N), >= 0.
float64 f
# Deformation chi = n_s . (p_e - p_s) (m); negative means the tool is off the surface.
float64 chi
# True while chi > 0 (the tool touches the surface).
bool in_contact
# Full contact wrench lambda exerted by the end-effector on the environment, in {I}, about the tool tip
# (force N, torque N m), paper eq. (7).
float64[6] wrench_world
# Tool-tip position in {I} (m).
float64[3] tool_position_world
