"""The planning package's executables (``ros2 run uv_navigation mapper|planner``)."""

from uv_common.launch import entry

mapper = entry('uv_planning.mapper_node')
planner = entry('uv_planning.planner_node')
