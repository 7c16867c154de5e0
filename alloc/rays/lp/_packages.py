"""The solver packages: imported on use, with the message that says how to install one, and HiGHS's quiet start."""

from __future__ import annotations

import importlib
from types import ModuleType

from ...errors import SolverUnavailableError

__all__ = ["HIGHS_FEASIBILITY_TOL", "importable", "quiet_highs", "require_package"]

#: Primal and dual feasibility tolerance given to every HiGHS-based backend.  HiGHS's
#: default (1e-7) stops simplex about 1e-9 short of the optimum on near-parallel
#: columns; 1e-9 reaches the exact boundary scale at no measurable cost.
HIGHS_FEASIBILITY_TOL: float = 1e-9


def quiet_highs(highspy: ModuleType) -> object:
    """A new ``highspy.Highs`` with output off, without HiGHS's start-up banner on stdout.

    The banner is printed by the C++ constructor, once per process, before any
    option can be set; the file descriptor is redirected for that one call.
    """
    import os
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.setOptionValue("output_flag", False)
    return h



def importable(module: str) -> bool:
    """True if ``module`` imports (a backend's ``is_available``)."""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


#: Packages that alloc itself requires (a missing one is a broken install, not an optional extra).
_REQUIRED = ("highspy", "scipy")


def require_package(module: str, method: str, pip_name: str | None = None) -> ModuleType:
    """Import an optional solver package or raise :class:`SolverUnavailableError`.

    Parameters
    ----------
    module : str
        The module to import, e.g. ``"clarabel"``.
    method : str
        The method that needs it (named in the message).
    pip_name : str, optional
        The name to ``pip install`` (default ``module``).
    """
    pip_name = module if pip_name is None else pip_name
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        extra = "" if pip_name in _REQUIRED else " (or every optional solver: pip install 'alloc[solvers]')"
        raise SolverUnavailableError(f"method {method!r} needs the package {pip_name}: pip install {pip_name}{extra}") from exc
