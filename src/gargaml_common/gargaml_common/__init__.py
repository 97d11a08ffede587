"""What the simulator node (fetch_sim_node) and the learner (gargaml_learner) share: the lowest layer.

- `stop_signals`: SIGINT / SIGTERM / SIGHUP as a stop request (standard library only).
- `ros_session`: the rclpy lifecycle of every entry point (init, stop signals, executor,
  nodes, a shutdown that never raises).
- `ros_convert`: numpy arrays <-> gargaml_msgs messages.

Nothing here imports fetch_sim_node, gargaml_learner or MuJoCo (test/test_imports.py checks
it); the submodules are imported one by one, so `stop_signals` loads no rclpy.
"""
