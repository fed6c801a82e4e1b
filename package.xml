<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uv_navigation</name>
  <version>0.1.0</version>
  <description>Path planning and following for an underwater vehicle: A* plus dynamic window,
    a discrete PD position-path regulator, a 6-DOF vehicle simulator with a fake radar, after
    "Development and Research of Path-Planning Module for Control System of Underwater Vehicle".</description>
  <maintainer email="uv-navigation@example.com">uv_navigation developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- /tf and /tf_static; without a ROS install, make setup builds it (scripts/build_msgs.sh tf2_msgs). -->
  <exec_depend>tf2_msgs</exec_depend>
  <!-- /obstacles; not released for Jazzy: its definitions are in scripts/msgs/nav2_dynamic_msgs (a
       package colcon builds: copy it into the workspace's src), and make setup builds it. -->
  <exec_depend>nav2_dynamic_msgs</exec_depend>
  <!-- /navigate_to_pose and /follow_waypoints: a Jazzy install has it from apt (ros-jazzy-nav2-msgs);
       without a ROS install, make setup builds the part used (scripts/build_msgs.sh nav2_msgs). -->
  <exec_depend>nav2_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- numba compiles A* and the vehicle dynamics (measured need: issue 5's speed target). -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- bag_reindex reads a killed recording's MCAP file with mcap's StreamReader. -->
  <exec_depend>python3-mcap-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
