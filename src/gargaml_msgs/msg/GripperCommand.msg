# A Cartesian gripper command: displacement of the gripper (5 cm per unit,
# clipped to [-1, 1]) and gripper opening (-1 closed, 1 open).
# Frame: dx dy dz are along the axes of the simulator's world frame ("world"):
# +x from the robot's base towards the table, +y to the robot's left, +z up.
# The mocap target moves by 0.05 m x (dx, dy, dz) per step (dt = 0.04 s); the
# gripper follows it (about 0.65 of it within one step in free space).
std_msgs/Header header
uint32 env_index                 # which environment instance of the node to step
uint64 seq                       # echoed in the resulting Observation.command_seq
float32 dx
float32 dy
float32 dz
float32 gripper                  # finger target change; ignored where the task blocks the gripper (all but PickAndPlace)
