"""Kept only so that code written against `gargaml_learner.bag.topics` still imports:
every topic name and message type is defined once, in `fetch_sim_node.interface`
(import it from there)."""
from fetch_sim_node.interface import (  # noqa: F401 - re-exported
    CLOCK_TOPIC, COMMAND_ARRAY_TYPE, COMMAND_TYPE, EPISODE_TOPIC, EPISODE_TYPE, GOAL_TYPE,
    OBSERVATION_ARRAY_TYPE, OBSERVATION_TYPE, SIM_COMMAND, SIM_COMMAND_BATCH, SIM_GOAL, SIM_NAMESPACE,
    SIM_OBSERVATION, SIM_OBSERVATION_BATCH, SIM_STATUS, SIM_STATUS_TYPE, STATUS_TOPIC, STATUS_TYPE,
    TRANSITION_TOPIC, TRANSITION_TYPE, normalize_namespace, sim_topic,
)
