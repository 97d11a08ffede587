# Health counters of a simulator node (latched, published on change and at 1 Hz).
std_msgs/Header header
string task
string goal_split
string mode                      # lockstep | realtime
uint32 num_envs
uint64 env_steps                 # total instance steps
uint64 resets                    # total instance resets
uint64 commands_rejected         # NaN/inf/wrong-size/bad-index commands refused
uint64 commands_clipped          # commands with a component outside [-1, 1] (clipped)
uint64 goals_refused             # hand-published goals outside the workspace / bad frame
uint64 callback_errors           # unexpected exceptions caught in callbacks
bool images_enabled
string last_warning
