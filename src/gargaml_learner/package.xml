<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gargaml_learner</name>
  <version>0.1.0</version>
  <description>SAC + goal-conditioned policies + HER, SAC+HER MTL and GARGAML, trained against fetch_sim_node over ROS 2, with MCAP bags.</description>
  <maintainer email="gargaml@example.com">GARGAML developers</maintainer>
  <license>MIT</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>gargaml_msgs</exec_depend>
  <exec_depend>gargaml_common</exec_depend>
  <exec_depend>fetch_sim_node</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- Python libraries: rosdep keys from rosdistro's rosdep/python.yaml; the *-pip keys that
       rosdistro lacks (mcap, rliable, imageio-ffmpeg, ray) are defined in the repository's
       rosdep.yaml (see README). Versions are pinned in requirements.txt. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-imageio</exec_depend>
  <exec_depend>python3-imageio-ffmpeg-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-rliable-pip</exec_depend>
  <exec_depend>python3-tensorboard-pip</exec_depend>
  <exec_depend>python3-ray-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
