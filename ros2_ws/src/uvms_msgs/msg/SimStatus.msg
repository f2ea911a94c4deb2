# Simulator health, published by uvms_sim/simulator on /uvms/sim_status (about 10 Hz).
#
# header.stamp: sim time; header.frame_id: "world_ned".
std_msgs/Header header

# Measured real-time factor over the last status period (sim seconds per wall second), and its target.
float64 real_time_factor
float64 real_time_factor_target
# Physics steps done so far and the physics step (s).
uint64 steps
float64 physics_dt
# Age of the last accepted tau (s of sim time); safe_command_active is true while the age exceeds
# the tau_timeout parameter and the simulator applies its documented safe command instead.
float64 tau_age
bool safe_command_active
# Count of tau messages rejected (NaN/Inf or wrong size) since start.
uint64 rejected_tau
# True in the last status of a run: the simulator stops (stop_reason says why).
bool finished
# Why the run stops: STOP_NONE=0 running; STOP_DURATION=1 the duration parameter was reached;
# STOP_DIVERGING=2 the plant state left what a vehicle-manipulator reaches physically (uvms_sim.plant_guard)
# or was not finite: the run stops there, with its bag readable, instead of integrating on.
uint8 STOP_NONE=0
uint8 STOP_DURATION=1
uint8 STOP_DIVERGING=2
uint8 stop_reason
# True when the scenario's true wall stiffness (contact.k or a scheduled k) lies outside the interval
# contact.k_range the controller is designed for (allowed only with contact.allow_k_outside_range).
bool k_outside_range
# Lockstep mode (parameter lockstep): each control period runs only once its tau has arrived.
# lockstep_timeouts counts the periods that ran without their tau after lockstep_timeout wall s.
bool lockstep
uint32 lockstep_timeouts
string message
