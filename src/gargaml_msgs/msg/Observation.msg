# One observation of one simulated Fetch environment, published after every
# reset and every step. `env_index` tells which of the node's environment
# instances it comes from (a node may host several).
std_msgs/Header header
uint32 env_index
string task                      # FetchReach | FetchPush | FetchSlide | FetchPickAndPlace
float32[] observation            # 10 (Reach) or 25 (object tasks)
float32[3] achieved_goal         # gripper (Reach) or object position, metres, world frame
float32[3] desired_goal          # goal position, metres, world frame
float32 reward                   # sparse reward of the last step (0/1 or -1/0 by the node's convention)
bool success                     # |achieved - desired| <= 0.05 m
bool is_first                    # true for the observation right after a reset
uint32 episode                   # episode counter of this environment instance
uint32 step                      # step within the episode, 0 right after reset
uint64 command_seq               # seq of the GripperCommand that produced it (0 after reset)
