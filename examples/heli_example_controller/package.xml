<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_example_controller</name>
  <version>0.1.0</version>
  <description>Example controller for the heli_ft_control testbed: a cascaded PD tracking law with gravity compensation and feed-forward, as a ROS 2 node (pd_controller) that follows the testbed's lockstep contract, and as an in-process controller plugin. A starting point for your own controller.</description>
  <maintainer email="heli-ft-control@example.org">heli_ft_control developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>heli_msgs</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
