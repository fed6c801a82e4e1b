"""The control package's executable (``ros2 run uv_navigation regulator``)."""

from uv_common.launch import entry

regulator = entry('uv_control.regulator_node')
