# What the plant applies now: which /uvms/tau command acts and since when. Published by the simulator with
# every state, before it (a robot's actuator driver would publish it). The free-running torque layer
# measures its actuation delay from it (acting_since - command_stamp) and knows what acted over each
# control period (derivation note D32).
#
# header.stamp: the plant's time of this report (the stamp of the state published with it);
# header.frame_id: "base_link_frd".
std_msgs/Header header

# What acts:
#   SOURCE_COMMAND=0: the /uvms/tau message stamped command_stamp
uint8 SOURCE_COMMAND=0
#   SOURCE_SAFE=1: the safe command tau = 0 (no valid tau for tau_timeout, or none yet without holding)
uint8 SOURCE_SAFE=1
#   SOURCE_HELD=2: nothing: the plant holds its initial state until the first tau (hold_until_first_tau)
uint8 SOURCE_HELD=2
uint8 source

# header.stamp of the acting /uvms/tau message (zero unless source is SOURCE_COMMAND).
builtin_interfaces/Time command_stamp
# The plant time from which it acts (the first physics step that applied it).
builtin_interfaces/Time acting_since
