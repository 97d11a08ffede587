# One environment transition as the learner saw it: the durable record of
# experience written to bags and replayed for offline training.
std_msgs/Header header
string run_id
string task
uint32 env_index
uint32 episode
uint32 step                      # step index t of (s_t, a_t, r_t, s_t+1)
float32[] observation
float32[3] achieved_goal
float32[3] desired_goal
float32[4] action
float32 reward
float32[] next_observation
float32[3] next_achieved_goal
bool success                     # success after the step
bool done                        # last step of the episode (time limit)
bool is_eval                     # collected by a deterministic evaluation rollout
