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
  <exec_depend>fetch_sim_node</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
