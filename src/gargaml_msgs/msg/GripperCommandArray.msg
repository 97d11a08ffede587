# Batched lockstep command for a simulator node hosting several environment
# instances: one message steps (or resets, or queries) many instances at once,
# and the node answers with exactly one ObservationArray echoing `seq`.
# header.frame_id carries the sender's session frame (docs/ROS_INTERFACE.md: one
# learner owns a lockstep simulator at a time). Actions: as in GripperCommand.msg.
uint8 STEP=0                     # step env_indices with `actions`
uint8 RESET=1                    # reset env_indices (seed: < 0 keeps the RNG stream)
uint8 QUERY=2                    # no change: reply with the current observations (link check)
std_msgs/Header header
uint64 seq                       # echoed in ObservationArray.command_seq
uint8 op
int64 seed                       # RESET only; instance i gets seed + i
uint32[] env_indices             # instances addressed, in order; empty = all instances 0..N-1
float64[] actions                # STEP: 4 per addressed instance, row-major (dx dy dz gripper)
