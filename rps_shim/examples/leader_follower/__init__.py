"""Leader-follower: one robot tours waypoints, the others follow in a chain."""

__all__ = ["leader_follower"]
