"""The GARGAML ROS 2 interface, defined once: names, message types, QoS, sizes.

Every side imports from here: the simulator node (node.py), the learner's
simulator client, `gargaml run` / `gargaml goal`, the learner node and the bag
tools. Plain data only: importing this module loads neither rclpy nor MuJoCo
(test/test_imports.py checks it), so the learner and the bag tools can
use it without pulling in the simulator. QoS profiles are `QosSpec` values;
`QosSpec.to_rclpy()` builds the rclpy profile when a node needs one, and
`QosSpec.as_dict()` is the plain form a bag's metadata records.

Simulator names are relative to the node's namespace (default `/fetch_sim`;
`--ros-args -r __ns:=/sim1` moves them all); `sim_topic(ns, SIM_OBSERVATION)`
gives the absolute name. The learner's topics live under its own namespace (`learner_topic`). The protocol
is described in docs/ROS_INTERFACE.md.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass

# ------------------------------------------------------------------ sizes
# ACTION_SIZE (GripperCommandArray.actions holds 4 per instance) and GOAL_SIZE: the simulator's
from .sim.sizes import ACTION_SIZE, GOAL_SIZE  # noqa: F401  (re-exported)
#: the range of the uint64 `seq` of a command (echoed in `command_seq`)
SEQ_MIN, SEQ_MAX = 0, 2**64 - 1
#: the range of a seed: the node's `seed` parameter and the services' `seed` fields are int64
SEED_MIN, SEED_MAX = -2**63, 2**63 - 1

# ------------------------------------------------------------------ the simulator node
SIM_NODE_NAME = "sim"
SIM_NAMESPACE = "/fetch_sim"
#: values of the node's `mode` parameter: one step per command, or a 25 Hz timer
MODES = ("lockstep", "realtime")

SIM_OBSERVATION = "observation"              # out: Observation, one per instance after each reset/step
SIM_OBSERVATION_BATCH = "observation_batch"  # out: ObservationArray, exactly one per command_batch
SIM_STATUS = "status"                        # out: SimStatus (latched health counters)
SIM_IMAGE = "image"                          # out: sensor_msgs/Image of instance 0 (publish_images)
SIM_COMMAND = "command"                      # in: GripperCommand (one instance)
SIM_COMMAND_BATCH = "command_batch"          # in: GripperCommandArray (the lockstep protocol)
SIM_GOAL = "goal"                            # in: PointStamped (hand-published goals)
SIM_SET_TASK = "set_task"                    # service: SetTask
SIM_RESET = "reset"                          # service: Reset

#: environment variable naming the pid of the process that started the node
#: (start_sim_process): the node exits when that parent is gone
SIM_PARENT_PID_ENV = "GARGAML_SIM_PARENT_PID"

#: frame_id values a hand-published goal may carry (goals are in the world frame)
WORLD_FRAME = "world"
GOAL_FRAMES = ("", WORLD_FRAME, "map")

# ------------------------------------------------------------------ one learner per simulator
# A learner's lockstep client claims the node with its first command; from then on the node
# serves that session only (docs/ROS_INTERFACE.md, "One learner per simulator"). The session
# travels in `header.frame_id` of every message the client sends (the messages have no other
# free string field), as a session frame: "gargaml_session=<id>;node=<client node>[;key=value]".
SESSION_KEY = "gargaml_session"
#: GripperCommandArray.op values: the .msg names STEP, RESET and QUERY (the same numbers, checked by
#: test/test_node_error_codes_ros.py; plain ints here so the node's ROS-free logic needs no messages)
OP_STEP, OP_RESET, OP_QUERY = 0, 1, 2
#: op of a session's set_task (travels in the same uint8): task and goal split in the session
#: frame, `seed` as for RESET
OP_SET_TASK = 3
#: the `error` of an ObservationArray reply, SetTask and Reset response (the .msg/.srv ERROR_*
#: numbers, checked by test/test_node_error_codes_ros.py)
ERROR_NONE, ERROR_BAD_REQUEST, ERROR_OWNED, ERROR_UNKNOWN_TASK, ERROR_UNKNOWN_GOAL_SPLIT, ERROR_INTERNAL = range(6)
#: how a refusal's `message` starts when another session owns the node: text for people; a client
#: tells that refusal by its code (ERROR_OWNED of ObservationArray, SetTask and Reset)
OWNED_REFUSAL = "simulator owned by another learner"
_FRAME_FORBIDDEN = (";", "=")


def session_frame(session: str, node: str, **fields: str) -> str:
    """`header.frame_id` of a session's messages: the session id, the client's fully qualified
    node name (the node frees itself when that node leaves the ROS graph) and optional fields
    (OP_SET_TASK: task, goal_split)."""
    items = {SESSION_KEY: session, "node": node, **fields}
    for key, value in items.items():
        if not value or any(c in str(value) for c in _FRAME_FORBIDDEN):
            raise ValueError(f"session frame field {key}={value!r} must be non-empty, without ';' or '='")
    return ";".join(f"{k}={v}" for k, v in items.items())


def parse_session_frame(frame_id: str) -> dict | None:
    """The fields of a session frame, or None for any other frame_id (an anonymous sender)."""
    if not frame_id.startswith(SESSION_KEY + "="):
        return None
    fields = {}
    for item in frame_id.split(";"):
        key, sep, value = item.partition("=")
        if not sep or not value:
            return None
        fields[key] = value
    return fields if "node" in fields else None


# ------------------------------------------------------------------ the learner
TRANSITION_TOPIC = "/gargaml/transition"     # Transition: one (s, a, r, s') as the learner saw it
EPISODE_TOPIC = "/gargaml/episode"           # EpisodeResult: each finished episode
STATUS_TOPIC = "/gargaml/status"             # TrainingStatus: a run's status (latched)
# a learner publishes its live episode and status topics under its namespace (`gargaml train
# --namespace`, default LEARNER_NAMESPACE: EPISODE_TOPIC, STATUS_TOPIC); a bag records them
# under the names above whatever the namespace, so every bag reads alike
LEARNER_NAMESPACE = "/gargaml"
#: published by `gargaml bag play --clock`
CLOCK_TOPIC = "/clock"

# ------------------------------------------------------------------ message types
OBSERVATION_TYPE = "gargaml_msgs/msg/Observation"
OBSERVATION_ARRAY_TYPE = "gargaml_msgs/msg/ObservationArray"
SIM_STATUS_TYPE = "gargaml_msgs/msg/SimStatus"
COMMAND_TYPE = "gargaml_msgs/msg/GripperCommand"
COMMAND_ARRAY_TYPE = "gargaml_msgs/msg/GripperCommandArray"
GOAL_TYPE = "geometry_msgs/msg/PointStamped"
IMAGE_TYPE = "sensor_msgs/msg/Image"
SET_TASK_TYPE = "gargaml_msgs/srv/SetTask"
RESET_TYPE = "gargaml_msgs/srv/Reset"
TRANSITION_TYPE = "gargaml_msgs/msg/Transition"
EPISODE_TYPE = "gargaml_msgs/msg/EpisodeResult"
STATUS_TYPE = "gargaml_msgs/msg/TrainingStatus"


# ------------------------------------------------------------------ QoS
@dataclass(frozen=True)
class QosSpec:
    """A keep-last QoS profile as plain data (policy names as rosbag2 writes them)."""

    depth: int
    reliability: str = "reliable"     # reliable | best_effort
    durability: str = "volatile"      # volatile | transient_local

    def to_rclpy(self):
        """The rclpy QoSProfile (imports rclpy, so only a node calls this)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        return QoSProfile(depth=self.depth, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy[self.reliability.upper()],
                          durability=DurabilityPolicy[self.durability.upper()])

    def as_dict(self) -> dict:
        """The policies a bag records for a topic offered with this profile."""
        return {"history": "keep_last", "depth": self.depth,
                "reliability": self.reliability, "durability": self.durability}


#: commands, goals and lockstep replies: nothing may be lost, late joiners get nothing old
RELIABLE_10 = QosSpec(depth=10)
#: status topics: a late subscriber still gets the last message
LATCHED_1 = QosSpec(depth=1, durability="transient_local")
#: the learner's episode results: a burst of N per batch must not overflow
RELIABLE_100 = QosSpec(depth=100)
#: camera images: the newest frame matters, old ones may drop (rclpy's qos_profile_sensor_data)
SENSOR_DATA = QosSpec(depth=5, reliability="best_effort")


def observation_qos(num_envs: int) -> QosSpec:
    """Per-instance observations: room for two rounds of every instance's message."""
    return QosSpec(depth=max(10, 2 * int(num_envs)))


# ------------------------------------------------------------------ namespaces
# a ROS 2 namespace: "/" and tokens of letters, digits and "_" that do not start with a digit
_NAMESPACE = re.compile(r"/|(/[A-Za-z_][A-Za-z0-9_]*)+")


def normalize_namespace(namespace: str) -> str:
    """'fetch_sim/' -> '/fetch_sim': the absolute form every tool uses."""
    return "/" + namespace.strip("/")


def check_namespace(namespace: str) -> str:
    """The absolute form of `namespace`; ValueError (one line) if ROS would refuse it: checked
    before any node exists, since rclpy's own error is a traceback from deep inside a publisher."""
    ns = normalize_namespace(namespace)
    if not _NAMESPACE.fullmatch(ns):
        raise ValueError(f"{ns[:80]!r} is not a valid ROS namespace (tokens of letters, digits and '_', "
                         "not starting with a digit)")
    return ns


def learner_topic(namespace: str, topic: str) -> str:
    """A learner's live name of EPISODE_TOPIC / STATUS_TOPIC:
    learner_topic('/lab/run1', STATUS_TOPIC) == '/lab/run1/status'."""
    return normalize_namespace(namespace).rstrip("/") + "/" + topic.rsplit("/", 1)[1]


def sim_topic(namespace: str, name: str) -> str:
    """Absolute name of a simulator topic or service:
    sim_topic('sim1', SIM_OBSERVATION) == '/sim1/observation'."""
    return normalize_namespace(namespace).rstrip("/") + "/" + name


# ------------------------------------------------------------------ the DDS domain
#: the largest ROS_DOMAIN_ID: DDS computes its UDP ports from it, and they overflow above
ROS_DOMAIN_ID_MAX = 232


def check_ros_domain(environ: dict[str, str] | None = None) -> None:
    """ValueError (one line) if $ROS_DOMAIN_ID is set to something DDS cannot use.

    Checked before anything starts: rcl / the DDS layer would fail later, with a traceback
    or only a DDS log line, after a simulator was started and its log written."""
    value = (os.environ if environ is None else environ).get("ROS_DOMAIN_ID", "")
    if value == "":  # unset or empty: ROS's default domain 0
        return
    # decimal without leading zeros: rcl reads "010" as octal 8 and refuses "08"
    if not re.fullmatch(r"0|[1-9][0-9]{0,2}", value) or int(value) > ROS_DOMAIN_ID_MAX:
        raise ValueError(f"ROS_DOMAIN_ID={value[:20]!r} is not a ROS domain id: it must be an integer in "
                         f"0..{ROS_DOMAIN_ID_MAX} (0..101 on Linux leave the ephemeral ports free)")


def check_seed(seed: int) -> int:
    """`seed`; ValueError (one line) outside the int64 range of the node's `seed` parameter
    (rclpy's own error says "<function ParameterValue.double_value ...> returned a result ...")."""
    if not SEED_MIN <= seed <= SEED_MAX:
        raise ValueError(f"seed must be an integer in [{SEED_MIN}, {SEED_MAX}] (an int64 ROS parameter), "
                         f"got {str(seed)[:30]}")
    return seed


def check_node_options(namespace: str, seed: int | None = None) -> str:
    """The absolute form of `namespace`; ValueError (one line) if a node could not start with
    it, with `seed` (when given) or in $ROS_DOMAIN_ID. Checked before rclpy starts."""
    ns = check_namespace(namespace)
    if seed is not None:
        check_seed(seed)
    check_ros_domain()
    return ns

