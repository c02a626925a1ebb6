"""Go to goal: drive robots to points or to poses with the library's controllers."""

__all__ = ["go_to_point_si", "go_to_point_uni", "go_to_pose_clf", "go_to_pose_hybrid"]
