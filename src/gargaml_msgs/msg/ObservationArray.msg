# Batched observations of several environment instances of one simulator node:
# the lockstep reply to a GripperCommandArray (also published by the realtime
# timer). Arrays are row-major, one row per entry of env_index. float64 so the
# values are bit-identical to the in-process simulator. Layout, frames and units
# of each row: as in Observation.msg.
# Values of `error` (why a command was rejected; SetTask.srv and Reset.srv use the same numbers):
uint8 ERROR_NONE=0               # accepted
uint8 ERROR_BAD_REQUEST=1        # a field out of range: action, env index, seq, op, SET_TASK frame
uint8 ERROR_OWNED=2              # another learner's lockstep session owns the node
uint8 ERROR_UNKNOWN_TASK=3       # SET_TASK: not one of the simulator's tasks
uint8 ERROR_UNKNOWN_GOAL_SPLIT=4 # SET_TASK: not one of train | test | all
uint8 ERROR_INTERNAL=5           # the node failed applying it (a bug: see its log)
std_msgs/Header header
uint64 command_seq               # seq of the GripperCommandArray answered (0: unsolicited)
bool accepted                    # false: the command was rejected (nothing changed); see error
uint8 error                      # ERROR_* above (ERROR_NONE when accepted)
string message                   # why a command was rejected, for people (match `error`, not this)
string task
string goal_split
string reward_type               # binary (0/1) | negative (-1/0)
uint32 num_envs                  # instances hosted by the node
uint32 observation_size
uint32 max_episode_steps
uint32[] env_index
float64[] observation            # len(env_index) * observation_size
float64[] achieved_goal          # len(env_index) * 3
float64[] desired_goal           # len(env_index) * 3
float64[] reward                 # reward of the last step
bool[] success
bool[] is_first                  # true right after a reset
uint32[] episode
uint32[] step                    # step within the episode, 0 right after reset
uint64 rejected_commands         # total commands rejected by the node so far
