"""Formation control: robots hold a shape relative to each other."""

__all__ = ["formation_control"]
