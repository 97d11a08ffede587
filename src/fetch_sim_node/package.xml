<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fetch_sim_node</name>
  <version>0.1.0</version>
  <description>MuJoCo simulation of the Fetch robotics tasks (Reach, Push, Slide, PickAndPlace) behind a ROS 2 node.</description>
  <maintainer email="gargaml@example.com">GARGAML developers</maintainer>
  <license>MIT</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>gargaml_msgs</exec_depend>
  <exec_depend>gargaml_common</exec_depend>
  <!-- Python libraries: rosdep keys (rosdistro's rosdep/python.yaml) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
