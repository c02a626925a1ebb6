"""Utilities of the Robotarium V2 API: barrier certificates, controllers, transformations, graphs, misc, sensors."""

__all__ = ["barrier_certificates", "controllers", "transformations", "graph", "misc", "sensors"]
