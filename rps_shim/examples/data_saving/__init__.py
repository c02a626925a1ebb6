"""Data saving: log an experiment's data to a file the testbed sends back."""

__all__ = ["leader_follower_save_data"]
