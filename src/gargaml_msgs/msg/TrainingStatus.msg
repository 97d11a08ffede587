# Periodic status of a learner run, for humans and tools.
std_msgs/Header header
string run_id
string algo
string state                     # starting | training | evaluating | finished | failed
uint32 epoch
uint32 epochs
uint64 env_steps
uint64 grad_updates
float32 train_success
float32 test_success
float32 env_steps_per_s
