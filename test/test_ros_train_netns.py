"""Simulators on another host of the same ROS domain, with no code change: two network
namespaces joined by a veth pair stand in for two hosts. Discovery is limited to that pair
(each namespace has only its loopback and its veth end, and names the other as static peer),
and Fast DDS uses UDP only, so the traffic really crosses the veth (no shared memory)."""
from __future__ import annotations

import os
import random
import re
import shutil
import subprocess

import pytest

from train_support import TINY, child_env, gargaml_argv, run_gargaml  # noqa: F401

pytestmark = pytest.mark.ros


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True)


@pytest.fixture
def two_hosts():
    """(ns_a, addr_a, ns_b, addr_b); skipped with the reason where namespaces cannot be made."""
    if shutil.which("ip") is None:
        pytest.skip("no `ip` command (iproute2) to make network namespaces")
    tag = f"{os.getpid() % 10000}{random.randrange(100)}"
    a, b = f"gga{tag}", f"ggb{tag}"
    made = _ip("netns", "add", a)
    if made.returncode != 0:
        pytest.skip(f"cannot make network namespaces here: {made.stderr.strip()}")
    try:
        net = f"10.{random.randrange(64, 250)}.{random.randrange(1, 250)}"
        steps = [("netns", "add", b), ("link", "add", f"v{a}", "type", "veth", "peer", "name", f"v{b}"),
                 ("link", "set", f"v{a}", "netns", a), ("link", "set", f"v{b}", "netns", b),
                 ("-n", a, "addr", "add", f"{net}.1/24", "dev", f"v{a}"),
                 ("-n", b, "addr", "add", f"{net}.2/24", "dev", f"v{b}"),
                 ("-n", a, "link", "set", f"v{a}", "up"), ("-n", b, "link", "set", f"v{b}", "up"),
                 ("-n", a, "link", "set", "lo", "up"), ("-n", b, "link", "set", "lo", "up")]
        for step in steps:
            r = _ip(*step)
            if r.returncode != 0:
                pytest.skip(f"cannot set up the veth pair ({' '.join(step)}): {r.stderr.strip()}")
        yield a, f"{net}.1", b, f"{net}.2"
    finally:
        for ns in (a, b):
            _stop_everything_in(ns)
            _ip("netns", "del", ns)


def _stop_everything_in(ns: str, timeout: float = 10.0) -> None:
    """SIGKILL every process still in the namespace and wait until none is left."""
    import signal
    import time

    deadline = time.monotonic() + timeout
    while True:
        pids = [int(p) for p in _ip("netns", "pids", ns).stdout.split()]
        if not pids:
            return
        assert time.monotonic() < deadline, f"processes left in {ns}: {pids}"
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        time.sleep(0.05)


def _in_netns(ns: str, peer: str, argv: list[str]) -> list[str]:
    return ["ip", "netns", "exec", ns, "env", "ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET", f"ROS_STATIC_PEERS={peer}",
            "FASTDDS_BUILTIN_TRANSPORTS=UDPv4", *argv]


def _veth_bytes(ns: str, dev: str) -> int:
    out = _ip("-n", ns, "-s", "link", "show", dev).stdout.split("\n")
    # "RX: bytes packets ..." then the numbers on the next line (same for TX)
    rx = int(out[out.index(next(l for l in out if "RX:" in l)) + 1].split()[0])
    tx = int(out[out.index(next(l for l in out if "TX:" in l)) + 1].split()[0])
    return rx + tx


def test_learner_trains_against_a_simulator_on_another_host(two_hosts, children, tmp_path):
    ns_a, addr_a, ns_b, addr_b = two_hosts
    env = child_env()
    env["ROS_DOMAIN_ID"] = str(random.randrange(101, 200))  # the two "hosts" share a domain of their own
    sim = children.start(_in_netns(ns_a, addr_b, gargaml_argv("sim", "--namespace", "/far", "--num-envs", "2")),
                         env=env, cwd=tmp_path)
    before = _veth_bytes(ns_b, f"v{ns_b}")
    learner = subprocess.run(_in_netns(ns_b, addr_a, gargaml_argv("train", "--attach", "/far", "--epochs", "1",
                                                                   "--run-dir", "runs/far", "--no-bag", *TINY)),
                             env=env, cwd=tmp_path, capture_output=True, text=True, timeout=180)
    out = learner.stdout + learner.stderr
    assert learner.returncode == 0, out
    assert "[train] simulators: /far (attached)" in out
    assert re.search(r"epoch\s+1/1 task FetchReach", out), out
    crossed = _veth_bytes(ns_b, f"v{ns_b}") - before
    assert crossed > 100_000, f"only {crossed} bytes crossed the veth pair"
    assert sim.poll() is None  # the remote simulator is not the learner's to stop
