<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_ft_control</name>
  <version>0.1.0</version>
  <description>Software-in-the-loop testbed for finite-time trajectory tracking of a small-scale unmanned helicopter with a high-order sliding-mode disturbance observer (Song et al., 2019): plant, reference, observer, controller and recorder nodes, an in-process simulator, and offline evaluation of rosbag2 MCAP bags.</description>
  <maintainer email="heli-ft-control@example.org">heli_ft_control developers</maintainer>
  <license>Apache-2.0</license>

  <depend>heli_msgs</depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
