"""ROS 2 adapters of the learner: the simulator client (lockstep stepping), CLI glue.

Names are imported lazily so `import gargaml_learner.ros` does not load rclpy.
"""
from __future__ import annotations

#: exported name -> the submodule defining it: the lockstep protocol, or the simulator processes
_EXPORTS = {"RosSimClient": "sim_client", "SimulatorTimeout": "sim_client", "SimulatorError": "sim_client",
            "start_sim_process": "sim_processes", "stop_sim_process": "sim_processes",
            "sim_command": "sim_processes"}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(name)
