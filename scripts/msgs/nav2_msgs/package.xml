<?xml version="1.0"?>
<package format="3">
  <name>nav2_msgs</name>
  <version>1.3.14</version>
  <description>The part of Nav2 Jazzy's nav2_msgs that uv_navigation serves (action/NavigateToPose,
    action/FollowWaypoints and msg/WaypointStatus, which the latter uses), built from their interface
    definitions by uv_navigation's scripts/build_msgs.sh for a venv with the ROS 2 Jazzy PyPI wheels.
    A real Jazzy install has the whole package from apt (ros-jazzy-nav2-msgs).</description>
  <maintainer email="uv-navigation@example.com">uv_navigation developers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>action_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>unique_identifier_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
