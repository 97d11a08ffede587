"""Bag write/read throughput for gargaml_msgs/msg/Transition messages.

Prints messages/s and MB/s (of CDR payload) for:
  write  BagWriter with pre-serialised CDR bytes      (the learner's fast path)
  write  BagWriter + encode_transition_cdr from numpy  (rclpy-free encoding inside the loop)
  write  BagWriter with rclpy message objects          (serialised inside, rclpy)
  write  BagWriter with rosbags message objects        (serialised inside, rosbags)
  write  raw mcap.writer.Writer, pre-serialised bytes  (baseline: no rosbag2 layer)
  write  rosbags rosbag2.Writer, pre-serialised bytes  (reference)
  read   open_bag().messages(raw=True) / decoded, read_transitions, raw mcap reader
  codec  encode_transition_cdr and rosbags deserialize_cdr alone (the Transition codec), and
         their share of wall time at the rate training makes transitions
Each figure is the best of --repeat interleaved rounds. Run: python benchmarks/bench_bag.py
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np


def make_messages(n: int, obs_dim: int, T: int = 50):
    from gargaml_msgs.msg import Transition
    from rclpy.serialization import serialize_message

    rng = np.random.default_rng(0)
    msgs = []
    for i in range(n):
        m = Transition()
        m.run_id, m.task = "bench", "FetchPush"
        m.env_index, m.episode, m.step = i % 2, i // (2 * T), (i // 2) % T
        m.observation = rng.standard_normal(obs_dim).astype(np.float32).tolist()
        m.next_observation = rng.standard_normal(obs_dim).astype(np.float32).tolist()
        m.achieved_goal = rng.standard_normal(3).astype(np.float32).tolist()
        m.desired_goal = rng.standard_normal(3).astype(np.float32).tolist()
        m.next_achieved_goal = rng.standard_normal(3).astype(np.float32).tolist()
        m.action = rng.uniform(-1, 1, 4).astype(np.float32).tolist()
        m.reward = float(rng.integers(0, 2))
        m.done = m.step == T - 1
        msgs.append(m)
    t0 = time.perf_counter()
    raw = [serialize_message(m) for m in msgs]
    ser_rate = n / (time.perf_counter() - t0)
    return msgs, raw, ser_rate


def round_robin(fns: dict, repeat: int) -> dict:
    """Best time of each callable over `repeat` rounds; rounds interleave the callables so
    that load from other processes on a shared machine hits all of them alike."""
    times: dict = {k: [] for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            times[k].append(fn())
    return {k: min(v) for k, v in times.items()}


#: transitions/s a training run makes on this machine (docs/BAGS.md): the codec's budget
TRAINING_TRANSITIONS_PER_S = 230


def codec_rates(fields: list[dict], raw: list[bytes], repeat: int) -> dict[str, float]:
    """msgs/s of the Transition codec alone: rosbags' serialiser and deserialiser."""
    from gargaml_learner.bag.definitions import default_registry
    from fetch_sim_node.interface import TRANSITION_TYPE
    from gargaml_learner.bag.transitions import encode_transition_cdr

    deserialize = default_registry().typestore.deserialize_cdr

    def encode():
        t0 = time.perf_counter()
        for f in fields:
            encode_transition_cdr(**f)
        return time.perf_counter() - t0

    def decode():
        t0 = time.perf_counter()
        for r in raw:
            deserialize(r, TRANSITION_TYPE)
        return time.perf_counter() - t0

    best = round_robin({"encode_transition_cdr (rosbags)": encode,
                        "deserialize_cdr (rosbags)": decode}, repeat)
    return {k: len(raw) / el for k, el in best.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=100_000)
    ap.add_argument("--obs-dim", type=int, default=25)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer as McapWriter
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer as RbWriter

    from gargaml_learner.bag import BagWriter, open_bag
    from gargaml_learner.bag.definitions import default_registry
    from fetch_sim_node.interface import TRANSITION_TOPIC, TRANSITION_TYPE
    from gargaml_learner.bag.transitions import read_transitions
    from gargaml_learner.bag.writer import DEFAULT_CHUNK_SIZE

    n = args.messages
    msgs, raw, ser_rate = make_messages(n, args.obs_dim)
    payload_mb = sum(len(r) for r in raw) / 1e6
    reg = default_registry()
    reg.ensure(TRANSITION_TYPE)
    rb_msgs = [reg.deserialize(r, TRANSITION_TYPE) for r in raw[: n]]
    tmp = Path(tempfile.mkdtemp(prefix="bench_bag_"))
    results: dict[str, float] = {}
    sizes: dict[str, int] = {}

    writes: dict = {}

    def run_bagwriter(items, label):
        def once():
            d = tmp / label
            shutil.rmtree(d, ignore_errors=True)
            t0 = time.perf_counter()
            w = BagWriter(d, fsync=False)
            t = w.add_topic(TRANSITION_TOPIC, TRANSITION_TYPE)
            ts = 1_700_000_000_000_000_000
            write = w.write
            for i, m in enumerate(items):
                write(t, m, ts + i)
            w.close()
            el = time.perf_counter() - t0
            sizes[label] = sum(p.stat().st_size for p in d.iterdir())
            return el
        writes[label] = once

    run_bagwriter(raw, "BagWriter bytes")

    from gargaml_learner.bag.transitions import encode_transition_cdr
    fields = [dict(run_id=m.run_id, task=m.task, env_index=m.env_index, episode=m.episode,
                   step=m.step, observation=np.asarray(m.observation, np.float32),
                   achieved_goal=np.asarray(m.achieved_goal, np.float32),
                   desired_goal=np.asarray(m.desired_goal, np.float32),
                   action=np.asarray(m.action, np.float32), reward=m.reward,
                   next_observation=np.asarray(m.next_observation, np.float32),
                   next_achieved_goal=np.asarray(m.next_achieved_goal, np.float32),
                   success=m.success, done=m.done) for m in msgs]

    class Encoded:  # encode inside the timed loop
        def __iter__(self):
            return (encode_transition_cdr(**f) for f in fields)

    run_bagwriter(Encoded(), "BagWriter encode_transition_cdr")
    run_bagwriter(msgs, "BagWriter rclpy objects")
    run_bagwriter(rb_msgs, "BagWriter rosbags objects")

    def raw_mcap():
        p = tmp / "raw.mcap"
        p.unlink(missing_ok=True)
        t0 = time.perf_counter()
        with open(p, "wb") as fh:
            w = McapWriter(fh, chunk_size=DEFAULT_CHUNK_SIZE, compression=CompressionType.ZSTD)
            w.start(profile="ros2", library="bench")
            enc, text = reg.definition(TRANSITION_TYPE)
            sid = w.register_schema(TRANSITION_TYPE, enc, text.encode())
            cid = w.register_channel(TRANSITION_TOPIC, "cdr", sid, {"offered_qos_profiles": ""})
            ts = 1_700_000_000_000_000_000
            add = w.add_message
            for i, r in enumerate(raw):
                add(cid, ts + i, r, ts + i, i + 1)
            w.finish()
        sizes["raw mcap Writer bytes"] = p.stat().st_size
        return time.perf_counter() - t0
    writes["raw mcap Writer bytes"] = raw_mcap

    def rosbags_writer():
        d = tmp / "rosbags"
        shutil.rmtree(d, ignore_errors=True)
        t0 = time.perf_counter()
        w = RbWriter(d, version=9, storage_plugin=StoragePlugin.MCAP)
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        with w:
            c = w.add_connection(TRANSITION_TOPIC, TRANSITION_TYPE, typestore=reg.typestore)
            ts = 1_700_000_000_000_000_000
            for i, r in enumerate(raw):
                w.write(c, ts + i, r)
        sizes["rosbags Writer bytes"] = sum(p.stat().st_size for p in d.iterdir())
        return time.perf_counter() - t0
    writes["rosbags Writer bytes"] = rosbags_writer
    results.update(round_robin(writes, args.repeat))

    bag = tmp / "BagWriter bytes"
    reads: dict[str, float] = {}

    def read_raw():
        t0 = time.perf_counter()
        k = sum(1 for _ in open_bag(bag).messages(raw=True))
        assert k == n
        return time.perf_counter() - t0

    def read_decoded():
        t0 = time.perf_counter()
        k = sum(1 for _ in open_bag(bag).messages())
        assert k == n
        return time.perf_counter() - t0

    def read_eps():
        t0 = time.perf_counter()
        eps = read_transitions(bag)
        assert eps.transitions == n
        return time.perf_counter() - t0

    def read_mcap():
        t0 = time.perf_counter()
        k = 0
        for p in sorted(bag.glob("*.mcap")):
            with open(p, "rb") as fh:
                k += sum(1 for _ in make_reader(fh).iter_messages())
        assert k == n
        return time.perf_counter() - t0

    reads.update(round_robin({
        "open_bag().messages(raw=True)": read_raw,
        "open_bag().messages() decoded": read_decoded,
        "read_transitions (episodes)": read_eps,
        "raw mcap reader iter_messages": read_mcap,
    }, args.repeat))

    avg = payload_mb * 1e6 / n
    print(f"{n} Transition messages, obs_dim {args.obs_dim}, {avg:.0f} B CDR each "
          f"({payload_mb:.1f} MB payload); best of {args.repeat}")
    print(f"rclpy serialize_message: {ser_rate:,.0f} msgs/s")
    print(f"{'write path':34s} {'msgs/s':>10s} {'MB/s':>7s} {'file MB':>8s}  vs raw mcap")
    base = results["raw mcap Writer bytes"]
    for k, el in results.items():
        print(f"{k:34s} {n / el:10,.0f} {payload_mb / el:7.1f} {sizes[k] / 1e6:8.2f}  {base / el:5.2f}x")
    print(f"{'read path':34s} {'msgs/s':>10s} {'MB/s':>7s}")
    for k, el in reads.items():
        print(f"{k:34s} {n / el:10,.0f} {payload_mb / el:7.1f}")
    print(f"{'Transition codec':34s} {'msgs/s':>10s}  share of wall time at "
          f"{TRAINING_TRANSITIONS_PER_S} transitions/s")
    for k, rate in codec_rates(fields, raw, args.repeat).items():
        print(f"{k:34s} {rate:10,.0f}  {100 * TRAINING_TRANSITIONS_PER_S / rate:.2f}%")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
