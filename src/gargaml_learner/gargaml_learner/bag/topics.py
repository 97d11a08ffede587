"""Topic names of the GARGAML ROS graph, defined once.

Everything that publishes, records, replays or reads these topics imports the
names from here (the learner, the simulator node, the bag tools).
"""
from __future__ import annotations

# --- learner -> bag / tools -------------------------------------------------
#: gargaml_msgs/msg/Transition: one (s_t, a_t, r_t, s_t+1) as the learner saw it.
TRANSITION_TOPIC = "/gargaml/transition"
#: gargaml_msgs/msg/EpisodeResult: outcome of each finished episode.
EPISODE_TOPIC = "/gargaml/episode"
#: gargaml_msgs/msg/TrainingStatus: periodic status of a learner run.
STATUS_TOPIC = "/gargaml/status"

# --- simulator (fetch_sim_node) ----------------------------------------------
#: gargaml_msgs/msg/Observation: published by the simulator after every reset/step.
OBSERVATION_TOPIC = "/fetch_sim/observation"
#: gargaml_msgs/msg/GripperCommand: commands the simulator executes.
COMMAND_TOPIC = "/fetch_sim/command"
#: gargaml_msgs/msg/ObservationArray: batched lockstep replies of a multi-env node.
OBSERVATION_ARRAY_TOPIC = "/fetch_sim/observations"
#: gargaml_msgs/msg/GripperCommandArray: batched lockstep commands.
COMMAND_ARRAY_TOPIC = "/fetch_sim/commands"
#: gargaml_msgs/msg/SimStatus: simulator health counters (latched).
SIM_STATUS_TOPIC = "/fetch_sim/status"

TRANSITION_TYPE = "gargaml_msgs/msg/Transition"
EPISODE_TYPE = "gargaml_msgs/msg/EpisodeResult"
STATUS_TYPE = "gargaml_msgs/msg/TrainingStatus"
OBSERVATION_TYPE = "gargaml_msgs/msg/Observation"
COMMAND_TYPE = "gargaml_msgs/msg/GripperCommand"
OBSERVATION_ARRAY_TYPE = "gargaml_msgs/msg/ObservationArray"
COMMAND_ARRAY_TYPE = "gargaml_msgs/msg/GripperCommandArray"
SIM_STATUS_TYPE = "gargaml_msgs/msg/SimStatus"

#: topic -> message type of the project's own topics.
TOPIC_TYPES = {
    TRANSITION_TOPIC: TRANSITION_TYPE,
    EPISODE_TOPIC: EPISODE_TYPE,
    STATUS_TOPIC: STATUS_TYPE,
    OBSERVATION_TOPIC: OBSERVATION_TYPE,
    COMMAND_TOPIC: COMMAND_TYPE,
    OBSERVATION_ARRAY_TOPIC: OBSERVATION_ARRAY_TYPE,
    COMMAND_ARRAY_TOPIC: COMMAND_ARRAY_TYPE,
    SIM_STATUS_TOPIC: SIM_STATUS_TYPE,
}

#: ROS 2 clock topic published by `gargaml bag play --clock`.
CLOCK_TOPIC = "/clock"
