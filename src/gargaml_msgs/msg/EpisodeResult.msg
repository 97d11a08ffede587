# Outcome of one finished episode.
std_msgs/Header header
string run_id
string task
string phase                     # train | eval | meta
uint32 epoch
uint32 episode
uint32 env_index
bool success                     # success at the episode's last step
float32 final_distance           # |achieved - desired| at the last step, metres
float32 episode_return
