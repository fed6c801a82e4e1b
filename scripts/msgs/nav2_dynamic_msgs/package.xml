<?xml version="1.0"?>
<package format="3">
  <name>nav2_dynamic_msgs</name>
  <version>0.0.1</version>
  <description>nav2_dynamic_msgs (Obstacle, ObstacleArray) of ros-navigation/navigation2_dynamic, built
    from their interface definitions by uv_navigation's scripts/build_msgs.sh for a venv with the
    ROS 2 Jazzy PyPI wheels.</description>
  <maintainer email="uv-navigation@example.com">uv_navigation developers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>unique_identifier_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
