"""Perception wrappers on the semantic observation."""

from nav_agent.perception.noisy_detector import NoisyDetector

__all__ = ["NoisyDetector"]
