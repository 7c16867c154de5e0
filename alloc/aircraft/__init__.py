"""Aircraft models: plant files, rotor effectiveness, aerodynamic build-up and tables, trim.

Submodules are imported on use; ``import alloc.aircraft`` itself loads only the
plant format and rotor model.
"""

from .envelope import cuboid_boundary_points, ellipsoid_boundary_points
from .plant import Plant, builtin_plants, load_plant
from .rotors import CHANNELS, effectiveness_matrix, hover_ams, hover_point, rotor_forces_moments, thrust_directions
from .trim import TrimResult, default_aero_model, trim

__all__ = [
    "Plant",
    "load_plant",
    "builtin_plants",
    "CHANNELS",
    "effectiveness_matrix",
    "thrust_directions",
    "rotor_forces_moments",
    "hover_point",
    "hover_ams",
    "trim",
    "TrimResult",
    "default_aero_model",
    "cuboid_boundary_points",
    "ellipsoid_boundary_points",
]
