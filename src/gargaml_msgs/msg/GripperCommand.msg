# A Cartesian gripper command: displacement of the gripper (5 cm per unit,
# clipped to [-1, 1]) and gripper opening (-1 closed, 1 open).
std_msgs/Header header
uint32 env_index                 # which environment instance of the node to step
uint64 seq                       # echoed in the resulting Observation.command_seq
float32 dx
float32 dy
float32 dz
float32 gripper
