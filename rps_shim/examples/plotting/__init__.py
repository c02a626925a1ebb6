"""Plotting: draw goals, labels and trails on the Robotarium's own figure."""

__all__ = ["go_to_pose_with_plotting"]
