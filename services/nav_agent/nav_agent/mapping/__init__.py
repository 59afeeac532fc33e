"""Semantic map from depth + semantic observations (see `semantic_map.SemanticMap`)."""

from nav_agent.mapping.projection import AgentPose, PointCloud, camera_points
from nav_agent.mapping.semantic_map import EXPLORED, OBSTACLES, SemanticMap

__all__ = ["EXPLORED", "OBSTACLES", "AgentPose", "PointCloud", "SemanticMap", "camera_points"]
