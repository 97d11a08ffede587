<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gargaml_common</name>
  <version>0.1.0</version>
  <description>What the GARGAML simulator node and learner share: the rclpy session of every entry point, stop signals, numpy/message conversions.</description>
  <maintainer email="gargaml@example.com">GARGAML developers</maintainer>
  <license>MIT</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>gargaml_msgs</exec_depend>
  <!-- Python libraries: rosdep keys (rosdistro's rosdep/python.yaml) -->
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
