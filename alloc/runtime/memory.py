"""Sizes refused before they exhaust memory: an estimate of a request's memory against what this machine has.

A request (directions, samples, grid points, table cells) is turned into an
estimate of the bytes its arrays take; :func:`require_memory` refuses it, with
the numbers, when the estimate exceeds :data:`MEMORY_FRACTION` of the memory
available now (``MemAvailable`` of ``/proc/meminfo``; the physical memory
where that file does not exist).
"""

from __future__ import annotations

import os

from ..errors import InputError

__all__ = ["MEMORY_FRACTION", "available_memory", "require_memory"]

#: The share of the available memory one request may take.
MEMORY_FRACTION = 0.5


def available_memory() -> int:
    """Bytes of memory available to a new allocation now (``MemAvailable``), else the physical memory.

    Returns
    -------
    int
        Bytes; a large number when neither can be read (the check then never refuses).
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 1 << 62


def require_memory(what: str, count: float, bytes_each: float, *, advice: str) -> None:
    """Refuse a request whose arrays would take more than :data:`MEMORY_FRACTION` of the available memory.

    Parameters
    ----------
    what : str
        The request, for the message (``"--directions 100000000"``).
    count : float
        Number of items (directions, samples, grid points).
    bytes_each : float
        Estimated bytes per item [B].
    advice : str
        What to ask for instead (``"ask for fewer directions"``).

    Raises
    ------
    InputError
        Naming the request, its estimate and the memory available.
    """
    need = float(count) * float(bytes_each)
    have = available_memory()
    if need > MEMORY_FRACTION * have:
        raise InputError(
            f"{what} needs about {need / 1e9:.3g} GB of memory ({count:.4g} x {bytes_each:.4g} bytes), more than half of the "
            f"{have / 1e9:.3g} GB available here: {advice}"
        )
