"""Topic names of the GARGAML ROS graph, defined once.

The learner, the bag tools and tests import the names from here. The
simulator node (fetch_sim_node) uses the relative names below under its
namespace (default ``/fetch_sim``; ``--ros-args -r __ns:=/sim1`` moves it), so
``sim_topic(ns, SIM_OBSERVATION)`` gives the absolute name for a namespace.
"""
from __future__ import annotations

# --- learner -> bag / tools -------------------------------------------------
#: gargaml_msgs/msg/Transition: one (s_t, a_t, r_t, s_t+1) as the learner saw it.
TRANSITION_TOPIC = "/gargaml/transition"
#: gargaml_msgs/msg/EpisodeResult: outcome of each finished episode.
EPISODE_TOPIC = "/gargaml/episode"
#: gargaml_msgs/msg/TrainingStatus: periodic status of a learner run.
STATUS_TOPIC = "/gargaml/status"

TRANSITION_TYPE = "gargaml_msgs/msg/Transition"
EPISODE_TYPE = "gargaml_msgs/msg/EpisodeResult"
STATUS_TYPE = "gargaml_msgs/msg/TrainingStatus"

# --- simulator (fetch_sim_node), relative to its namespace -------------------
SIM_NAMESPACE = "/fetch_sim"
SIM_OBSERVATION = "observation"  # gargaml_msgs/msg/Observation (every reset/step)
SIM_COMMAND = "command"  # gargaml_msgs/msg/GripperCommand
SIM_OBSERVATION_BATCH = "observation_batch"  # gargaml_msgs/msg/ObservationArray (lockstep replies)
SIM_COMMAND_BATCH = "command_batch"  # gargaml_msgs/msg/GripperCommandArray (lockstep commands)
SIM_STATUS = "status"  # gargaml_msgs/msg/SimStatus (latched)
SIM_GOAL = "goal"  # geometry_msgs/msg/PointStamped (hand-published goals)

OBSERVATION_TYPE = "gargaml_msgs/msg/Observation"
COMMAND_TYPE = "gargaml_msgs/msg/GripperCommand"
OBSERVATION_ARRAY_TYPE = "gargaml_msgs/msg/ObservationArray"
COMMAND_ARRAY_TYPE = "gargaml_msgs/msg/GripperCommandArray"
SIM_STATUS_TYPE = "gargaml_msgs/msg/SimStatus"
GOAL_TYPE = "geometry_msgs/msg/PointStamped"


def normalize_namespace(namespace: str) -> str:
    """'fetch_sim/' -> '/fetch_sim': the absolute form every tool uses."""
    return "/" + namespace.strip("/")


def sim_topic(namespace: str, name: str) -> str:
    """Absolute topic of a simulator node: sim_topic('/sim1', SIM_OBSERVATION) == '/sim1/observation'."""
    return namespace.rstrip("/") + "/" + name


#: absolute names in the default simulator namespace
OBSERVATION_TOPIC = sim_topic(SIM_NAMESPACE, SIM_OBSERVATION)
COMMAND_TOPIC = sim_topic(SIM_NAMESPACE, SIM_COMMAND)
OBSERVATION_ARRAY_TOPIC = sim_topic(SIM_NAMESPACE, SIM_OBSERVATION_BATCH)
COMMAND_ARRAY_TOPIC = sim_topic(SIM_NAMESPACE, SIM_COMMAND_BATCH)
SIM_STATUS_TOPIC = sim_topic(SIM_NAMESPACE, SIM_STATUS)
GOAL_TOPIC = sim_topic(SIM_NAMESPACE, SIM_GOAL)

#: topic -> message type of the project's own topics (default simulator namespace).
TOPIC_TYPES = {
    TRANSITION_TOPIC: TRANSITION_TYPE,
    EPISODE_TOPIC: EPISODE_TYPE,
    STATUS_TOPIC: STATUS_TYPE,
    OBSERVATION_TOPIC: OBSERVATION_TYPE,
    COMMAND_TOPIC: COMMAND_TYPE,
    OBSERVATION_ARRAY_TOPIC: OBSERVATION_ARRAY_TYPE,
    COMMAND_ARRAY_TOPIC: COMMAND_ARRAY_TYPE,
    SIM_STATUS_TOPIC: SIM_STATUS_TYPE,
    GOAL_TOPIC: GOAL_TYPE,
}

#: ROS 2 clock topic published by `gargaml bag play --clock`.
CLOCK_TOPIC = "/clock"
