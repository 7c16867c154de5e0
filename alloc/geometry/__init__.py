"""Geometry of attainable moment sets: zonotope facets, vertices, volume, directions."""

from .ams import AttainableMomentSet
from .directions import uniform_directions

__all__ = ["AttainableMomentSet", "uniform_directions"]
