"""Consensus: robots on a fixed graph meet at a common point."""

__all__ = ["consensus"]
