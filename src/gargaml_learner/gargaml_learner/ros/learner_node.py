"""The learner's ROS side: publishes its state and logs its experience to a bag.

`LearnerNode` is a thin adapter between the learning core's `Trainer`
callbacks and ROS: every transition the trainer sees becomes a
`gargaml_msgs/msg/Transition` in the run's bag, every finished episode an
`EpisodeResult` (bag + topic), every epoch a `TrainingStatus` (topic + bag).
The simulator traffic (batched commands and observations) is tapped from the
`RosSimClient` and written to the bag under the simulator's topic names.

Bag files are split at every epoch boundary, before the epoch's checkpoint is
written, so a resumed run keeps exactly `epoch` complete files (see
docs/BAGS.md) and nothing is duplicated or lost.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from fetch_sim_node.interface import (COMMAND_ARRAY_TYPE, EPISODE_TOPIC, EPISODE_TYPE, LATCHED_1,
                                      LEARNER_NAMESPACE, OBSERVATION_ARRAY_TYPE, RELIABLE_10, RELIABLE_100,
                                      SIM_COMMAND_BATCH, SIM_OBSERVATION_BATCH, STATUS_TOPIC, STATUS_TYPE,
                                      TRANSITION_TOPIC, TRANSITION_TYPE, learner_topic, sim_topic)

# the QoS LearnerNode offers its topics with; the bag records the same (so `bag play`
# republishes /gargaml/status latched, as the live node does). Transitions go to the
# bag only, recorded as a default reliable publisher would offer them.
TRANSITION_QOS, EPISODE_QOS, STATUS_QOS = RELIABLE_10, RELIABLE_100, LATCHED_1


class ExperienceBag:
    """The run's bag: transitions, episodes, status and the simulator traffic.

    One file per epoch (`end_epoch()` splits). `resume_epochs=n` reopens the
    bag of an interrupted run keeping its first n files (the checkpoint's epoch).
    """

    def __init__(self, directory: str | Path, run_id: str, *, resume_epochs: int | None = None,
                 custom_data: dict[str, str] | None = None) -> None:
        from ..bag.writer import BagWriter

        self.directory = Path(directory)
        self.run_id = run_id
        custom = {"run_id": run_id, **(custom_data or {})}
        if resume_epochs is None:
            self.writer = BagWriter(self.directory, custom_data=custom)
        else:
            self.writer = BagWriter.open_for_resume(self.directory, keep_files=resume_epochs,
                                                    custom_data=custom)
        for name, msgtype, qos in ((TRANSITION_TOPIC, TRANSITION_TYPE, TRANSITION_QOS),
                                   (EPISODE_TOPIC, EPISODE_TYPE, EPISODE_QOS),
                                   (STATUS_TOPIC, STATUS_TYPE, STATUS_QOS)):
            if name not in self.writer.topics:
                self.writer.add_topic(name, msgtype, qos.as_dict())

    def tap_simulator(self, namespace: str) -> None:
        """Record a simulator's lockstep traffic (see LearnerNode.on_sim_message)."""
        for name, msgtype in ((SIM_COMMAND_BATCH, COMMAND_ARRAY_TYPE), (SIM_OBSERVATION_BATCH, OBSERVATION_ARRAY_TYPE)):
            if sim_topic(namespace, name) not in self.writer.topics:
                self.writer.add_topic(sim_topic(namespace, name), msgtype)

    def write(self, topic: str, data: bytes, stamp_ns: int | None = None) -> None:
        self.writer.write(topic, data, stamp_ns)

    def end_epoch(self) -> int:
        """Close the epoch's file; returns the number of complete files."""
        return self.writer.split()

    @property
    def message_counts(self) -> dict[str, int]:
        return self.writer.topic_message_counts()

    def close(self) -> None:
        self.writer.close()


class LearnerNode:
    """Publishes a run's episodes and status, and records its experience.

    Wraps an rclpy node (topics <namespace>/episode and <namespace>/status, by default
    /gargaml/...) and an optional `ExperienceBag`. Its `on_*` methods are the Trainer's callbacks.
    The rclpy context is the caller's (`context`, default rclpy's default one), initialised
    and shut down by its RosSession; `close()` destroys the node only.
    """

    def __init__(self, run_id: str, algo: str, epochs: int, bag: ExperienceBag | None = None,
                 node_name: str = "gargaml_learner", namespace: str = LEARNER_NAMESPACE, context=None) -> None:
        import rclpy
        from rclpy.serialization import serialize_message

        from gargaml_msgs.msg import EpisodeResult, TrainingStatus

        self.node = rclpy.create_node(node_name, namespace=namespace, context=context)
        self.status_topic = learner_topic(namespace, STATUS_TOPIC)
        self._collision_checked = False
        self.run_id, self.algo, self.epochs = run_id, algo, epochs
        self.bag = bag
        self._serialize = serialize_message
        from ..bag.transitions import encode_transition_cdr
        self._encode_transition = encode_transition_cdr
        self._EpisodeResult, self._TrainingStatus = EpisodeResult, TrainingStatus
        self.episode_pub = self.node.create_publisher(EpisodeResult, learner_topic(namespace, EPISODE_TOPIC),
                                                      EPISODE_QOS.to_rclpy())
        self.status_pub = self.node.create_publisher(TrainingStatus, self.status_topic, STATUS_QOS.to_rclpy())
        self.epoch = 0
        self.env_steps = 0
        self.grad_updates = 0
        self._train_episode_base = 0
        self._eval_index = 0
        self._last_status = {"train_success": float("nan"), "test_success": float("nan")}
        self._t0 = time.perf_counter()
        self._steps0 = 0

    # ------------------------------------------------------------ trainer callbacks
    def on_transition(self, batch: dict) -> None:
        """Trainer callback: one batched env step -> N Transition messages in the bag."""
        self.env_steps = int(batch["env_steps"])
        if self.bag is None:
            return
        t = int(batch["t"])
        phase = batch["phase"]
        n = batch["obs"].shape[0]
        # tasks collected side by side report each group's steps on its own, with the episodes
        # of the groups before it in the round as an offset (on_episode_end then counts them all)
        episode_base = self._episode_base(phase) + int(batch.get("episode_offset", 0))
        done = t == self._episode_length - 1
        stamp = time.time_ns()
        task, is_eval = batch["task"], phase == "eval"
        obs_size = self._obs_sizes[task]  # the trainer zero-pads smaller observations
        f32 = np.float32
        obs, next_obs = batch["obs"][:, :obs_size].astype(f32), batch["next_obs"][:, :obs_size].astype(f32)
        ag, next_ag = batch["achieved_goal"].astype(f32), batch["next_achieved_goal"].astype(f32)
        goal, action = batch["desired_goal"].astype(f32), batch["action"].astype(f32)
        reward, success = batch["reward"], batch["success"]
        # the bag module's encoder (rosbags' serialiser): decodes like rclpy's serialize_message
        # (tested there), from numpy arrays without filling an rclpy message, zeroed padding
        encode, write = self._encode_transition, self.bag.write
        for i in range(n):
            write(TRANSITION_TOPIC, encode(
                run_id=self.run_id, task=task, env_index=i, episode=episode_base + i, step=t,
                observation=obs[i], achieved_goal=ag[i], desired_goal=goal[i], action=action[i],
                reward=float(reward[i]), next_observation=next_obs[i], next_achieved_goal=next_ag[i],
                success=bool(success[i]), done=done, is_eval=is_eval, stamp_ns=stamp), stamp)

    def on_episode_end(self, episodes) -> None:
        """Trainer callback: a batch of N finished episodes -> EpisodeResult messages."""
        base = self._episode_base(episodes.phase)
        stamp = time.time_ns()
        for i in range(len(episodes.success)):
            msg = self._EpisodeResult()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            msg.run_id, msg.task, msg.phase = self.run_id, episodes.task, episodes.phase
            msg.epoch, msg.episode, msg.env_index = self.epoch, base + i, i
            msg.success = bool(episodes.success[i])
            msg.final_distance = float(np.linalg.norm(episodes.ag[i, -1] - episodes.goal[i]))
            msg.episode_return = float(episodes.rewards[i].sum())
            self.episode_pub.publish(msg)
            if self.bag is not None:
                self.bag.write(EPISODE_TOPIC, self._serialize(msg), stamp)
        n = len(episodes.success)
        if episodes.phase == "eval":
            self._eval_index += n
        else:
            self._train_episode_base += n

    def on_epoch_end(self, row: dict) -> None:
        """Trainer callback (before the epoch's checkpoint): status, then close the epoch's bag file."""
        self.epoch = int(row["epoch"])
        self.grad_updates = int(row.get("grad_updates", 0))
        self._last_status = {"train_success": float(row.get("train_success", float("nan"))),
                             "test_success": float(row.get("test_success", float("nan")))}
        self._eval_index = 0
        status = self.publish_status("training" if self.epoch < self.epochs else "finished")
        if self.bag is not None:
            self.bag.write(STATUS_TOPIC, self._serialize(status))
            files = self.bag.end_epoch()
            if files != self.epoch:
                raise RuntimeError(f"bag {self.bag.directory} has {files} complete files after epoch "
                                   f"{self.epoch}: expected one file per epoch")

    def on_sim_message(self, topic: str, msg) -> None:
        """RosSimClient tap: a command sent or an observation received."""
        if self.bag is not None:
            self.bag.write(topic, self._serialize(msg))

    # ------------------------------------------------------------ status
    def publish_status(self, state: str):
        msg = self._TrainingStatus()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.run_id, msg.algo, msg.state = self.run_id, self.algo, state
        msg.epoch, msg.epochs = self.epoch, self.epochs
        msg.env_steps, msg.grad_updates = self.env_steps, self.grad_updates
        msg.train_success = self._last_status["train_success"]
        msg.test_success = self._last_status["test_success"]
        elapsed = time.perf_counter() - self._t0
        msg.env_steps_per_s = float((self.env_steps - self._steps0) / elapsed) if elapsed > 0 else 0.0
        self.status_pub.publish(msg)
        if state != "starting":  # by the first epoch's end, discovery has seen any other learner
            self.warn_if_shared()
        return msg

    def warn_if_shared(self) -> bool:
        """Once: say so on stderr when another publisher shares this learner's status topic
        (two runs on one namespace and domain mix their live topics; bags and runs stay apart)."""
        if self._collision_checked:
            return False
        self._collision_checked = True
        others = self.node.count_publishers(self.status_topic) - 1
        if others > 0:
            print(f"warning: {others} other publisher(s) on {self.status_topic}: another learner runs on this "
                  "namespace and ROS domain, so the live episode/status topics mix two runs (its bag and run "
                  "directory stay separate); give each run its own --namespace", file=sys.stderr, flush=True)
        return others > 0

    def start(self, trainer) -> None:
        """Align counters with a (possibly resumed) trainer before training starts."""
        self.epoch, self.env_steps = trainer.epoch, trainer.env_steps
        self._train_episode_base = trainer.episodes
        self._episode_length = int(trainer.cfg.max_episode_steps)
        self._obs_sizes = dict(trainer.task_obs_dims)
        self._steps0, self._t0 = trainer.env_steps, time.perf_counter()
        self.publish_status("starting")

    def _episode_base(self, phase: str) -> int:
        # Eval episodes are numbered per epoch from 10^6 * (epoch + 1) so that they never collide
        # with training episodes and a resumed epoch renumbers them identically.
        if phase == "eval":
            return 1_000_000 * (self.epoch + 1) + self._eval_index
        return self._train_episode_base

    def close(self) -> None:
        self.node.destroy_node()
