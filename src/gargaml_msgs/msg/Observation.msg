# One observation of one simulated Fetch environment, published after every
# reset and every step. `env_index` tells which of the node's environment
# instances it comes from (a node may host several).
std_msgs/Header header
uint32 env_index
string task                      # FetchReach | FetchPush | FetchSlide | FetchPickAndPlace
# Frames and units: positions in metres in the world frame (header.frame_id
# "world"; +x from the robot's base towards the table, +z up); velocities are
# per step (metres per 0.04 s step, radians per step for rotations).
# observation layout (index: field):
#   Reach (10):  0-2 grip_pos, 3-4 gripper_state (finger positions), 5-7 grip_velp,
#                8-9 gripper_vel
#   object tasks (25): 0-2 grip_pos, 3-5 object_pos, 6-8 object_rel_pos
#                (object - gripper), 9-10 gripper_state, 11-13 object_rot (euler xyz,
#                rad), 14-16 object_velp (relative to the gripper), 17-19 object_velr,
#                20-22 grip_velp, 23-24 gripper_vel
float32[] observation            # 10 (Reach) or 25 (object tasks)
float32[3] achieved_goal         # gripper (Reach) or object position, metres, world frame
float32[3] desired_goal          # goal position, metres, world frame
float32 reward                   # sparse reward of the last step (0/1 or -1/0 by the node's convention)
bool success                     # |achieved - desired| <= 0.05 m
bool is_first                    # true for the observation right after a reset
uint32 episode                   # episode counter of this environment instance
uint32 step                      # step within the episode, 0 right after reset
uint64 command_seq               # seq of the GripperCommand that produced it (0 after reset)
