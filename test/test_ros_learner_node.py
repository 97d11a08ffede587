"""The learner node's live topics: under its namespace, and a shared namespace is reported.

Runs in a child process so that its rclpy context never meets the test process's.
"""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from gargaml_learner.cli import main

pytestmark = pytest.mark.ros

SCRIPT = r"""
import json, sys, time
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from gargaml_msgs.msg import TrainingStatus
from gargaml_common.ros_session import RosSession
from gargaml_learner.ros.learner_node import LearnerNode

ros = RosSession(signals=False, executor=None).open()   # as `gargaml train` opens it
learner = LearnerNode("run_a", "sac_her", 3, namespace=sys.argv[1], context=ros.context)
listener = rclpy.create_node("status_listener")
got = []
latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
listener.create_subscription(TrainingStatus, sys.argv[1] + "/status", got.append, latched)
if sys.argv[2] == "shared":  # another learner's status publisher on the same topic
    rival = listener.create_publisher(TrainingStatus, sys.argv[1] + "/status", latched)
    deadline = time.monotonic() + 10
    while learner.node.count_publishers(learner.status_topic) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
learner.publish_status("training")
deadline = time.monotonic() + 10
while not got and time.monotonic() < deadline:
    rclpy.spin_once(listener, timeout_sec=0.1)
topics = sorted(n for n, _ in learner.node.get_publisher_names_and_types_by_node("gargaml_learner", sys.argv[1]))
print("RESULT " + json.dumps({"run_ids": [m.run_id for m in got], "topics": topics}), flush=True)
listener.destroy_node()
learner.close()
ros.close()
"""


def _run(children, namespace: str, mode: str) -> tuple[dict, str]:
    proc = children.python("-c", SCRIPT, namespace, mode, stderr=subprocess.PIPE)
    out, err = proc.communicate(timeout=60)
    line = [ln for ln in out.splitlines() if ln.startswith("RESULT ")]
    assert proc.returncode == 0 and line, err[-2000:]
    return json.loads(line[0].removeprefix("RESULT ")), err


def test_live_topics_are_under_the_learners_namespace(children):
    result, err = _run(children, "/lab/run_a", "alone")
    assert result["run_ids"] == ["run_a"]
    assert {"/lab/run_a/episode", "/lab/run_a/status"} <= set(result["topics"])
    assert not any(t.startswith("/gargaml/") for t in result["topics"])
    assert "warning" not in err


def test_a_second_publisher_on_the_status_topic_is_reported_once(children):
    _, err = _run(children, "/gargaml", "shared")
    assert err.count("warning: 1 other publisher(s) on /gargaml/status") == 1
    assert "--namespace" in err


def test_a_bad_namespace_is_one_error_line(capsys):
    with pytest.raises(SystemExit) as e:
        main(["train", "--namespace", "/1bad", "--in-process"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "argument --namespace: '/1bad' is not a valid ROS namespace" in err and "Traceback" not in err
