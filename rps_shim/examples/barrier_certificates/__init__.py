"""Barrier certificates: minimally change nominal commands so robots never collide."""

__all__ = ["si_barriers", "uni_barriers"]
