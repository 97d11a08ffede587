"""ROS 2 adapters of the learner: the simulator client (lockstep stepping), CLI glue.

Names are imported lazily so `import gargaml_learner.ros` does not load rclpy.
"""
from __future__ import annotations

__all__ = ["RosSimClient", "SimulatorTimeout", "SimulatorError", "start_sim_process",
           "stop_sim_process", "sim_command"]


def __getattr__(name):
    if name in __all__:
        from . import sim_client
        return getattr(sim_client, name)
    raise AttributeError(name)
