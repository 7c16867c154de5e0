"""The plant and the requirements a command's options name, and how a report records them."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from ..errors import AllocError

__all__ = ["builtin_name", "load_plant_arg", "plant_label", "plant_record", "requirements_from_args", "requirements_si", "tilts_text"]


def load_plant_arg(args: argparse.Namespace, *, aerodynamics: bool = True):
    """The plant of ``--plant`` with the tilts of ``--tilt-deg`` applied (:meth:`Plant.tilts_from_deg`), and the
    aerodynamic model it is analysed with (:class:`~alloc.aircraft.aero_source.AeroSource`; None when
    ``aerodynamics`` is False: the command uses none)."""
    from ..aircraft import load_plant
    from ..aircraft.aero_source import aero_model

    if getattr(args, "no_cache", False):
        os.environ["ALLOC_NO_CACHE"] = "1"  # every aero_model call of this run, the analysis's included
    plant = load_plant(args.plant)
    if getattr(args, "tilt_deg", None) is not None:
        try:
            plant = plant.with_tilts(plant.tilts_from_deg(args.tilt_deg))
        except AllocError as exc:
            raise type(exc)(f"--tilt-deg: {exc}") from None
    return plant, (aero_model(plant)[1] if aerodynamics else None)


def builtin_name(plant) -> str | None:
    """The built-in plant's name when ``plant`` was read from alloc's own file of that name, else None."""
    from ..runtime.data import builtin_plants, data_folder

    if not plant.source or plant.name not in builtin_plants():
        return None
    try:
        same = Path(plant.source).resolve() == (data_folder() / "plants" / f"{plant.name}.toml").resolve()
    except OSError:
        return None
    return plant.name if same else None


def plant_label(plant) -> str:
    """The plant's name, and its file's name when it is not the built-in plant of that name (titles, printed lines)."""
    if builtin_name(plant):
        return plant.name
    return f"{plant.name} ({Path(plant.source).name})" if plant.source else f"{plant.name} (made in code)"


def tilts_text(plant) -> str:
    """The tilts of a plant as printed: ``tilts +5 -5 ... deg``."""
    return "tilts " + " ".join(f"{v:+.4g}" for v in np.degrees(plant.tilts_rad)) + " deg"


def plant_record(plant, aero=None) -> dict[str, object]:
    """Which plant ran, for every output: name, file (built-in or path), the file's SHA-256, the tilts in effect
    and the aerodynamic model (``aero``, an :class:`~alloc.aircraft.aero_source.AeroSource`; None: not used)."""
    source = Path(plant.source) if plant.source else None
    return {
        "name": plant.name,
        "builtin": builtin_name(plant),
        "file": None if source is None else str(source),
        "file_sha256": plant.source_sha256 or None,
        "tilts_deg": [float(v) for v in np.degrees(plant.tilts_rad)],
        "aerodynamics": None if aero is None else aero.to_dict(),
    }


def requirements_from_args(args: argparse.Namespace, *, n_beta: tuple[int, ...] | None = None):
    """The command's requirements: ``--requirements`` with whichever of the requirement options it has.

    ``n_beta`` replaces ``--n-beta`` (a command's own default grid).
    """
    from ..controllability.requirements import requirements_for

    return requirements_for(
        args.requirements,
        channels=getattr(args, "channels", None),
        n_beta=n_beta if n_beta is not None else getattr(args, "n_beta", None),
        n_attitude=getattr(args, "n_attitude", None),
        directions=getattr(args, "directions", None),
        n_uniform=getattr(args, "n_uniform", None),
    )


def requirements_si(req) -> dict[str, object]:
    """A :class:`~alloc.controllability.requirements.Requirements` as JSON in SI, the units of the results beside it.

    ``Requirements.to_dict()`` gives the scales and the maneuver in the
    units of a requirements file (rates in deg/s²); a report states one
    convention, so here they are the exact SI values (n_z in 1, rates in
    rad/s²).  Angles keep their ``_deg`` keys, speeds their ``_m_s`` keys.
    """
    out = req.to_dict()
    out["scales"] = {c: float(req.scales[c]) for c in req.channels}
    out["maneuver"] = {c: float(req.maneuver[c]) for c in req.channels}
    out.pop("units", None)
    return out
