"""Where the 3-D mapper's message conversions were: kept importable here for the planner node.

The 3-D mapping is the mapper node's (:mod:`uv_planning.mapper_node`, ``mode: 3d``) with the voxel
map behind the one pipeline (:mod:`uv_planning.mapper`); the conversions live in
:mod:`uv_planning.conversions`, the pose history in :mod:`uv_common.pose_history`.
"""

from uv_common.frames import SpatialPoseHistory as PoseHistory3D
from uv_planning.conversions import cloud_xyz, xyz_cloud

__all__ = ['PoseHistory3D', 'cloud_xyz', 'xyz_cloud']
