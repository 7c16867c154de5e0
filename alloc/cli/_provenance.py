"""Where a report came from: alloc's version and commit, the packages, Python, CPU, time and command line."""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["provenance"]

#: The packages whose versions every report records.
PACKAGES: tuple[str, ...] = ("numpy", "scipy", "highspy", "clarabel", "cvxpy", "numba", "matplotlib")


def provenance() -> dict[str, object]:
    """Where a report came from: alloc's version and commit, the packages, Python, CPU, time and command line.

    Written into every report JSON (``"provenance"``) so that timings and
    results can be cited with what produced them.

    Returns
    -------
    dict
        ``alloc``, ``commit`` (None outside a source checkout), ``packages``
        (name to version, None when not installed), ``python``, ``cpu``,
        ``cores``, ``timestamp`` (UTC, ISO 8601) and ``command``.
    """
    import datetime
    import platform

    from .. import __version__

    return {
        "alloc": __version__,
        "commit": _source_commit(),
        "packages": {name: _version(name) for name in PACKAGES},
        "python": platform.python_version(),
        "cpu": _cpu_name(),
        "cores": os.cpu_count(),
        "timestamp": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": "alloc " + " ".join(sys.argv[1:]) if Path(sys.argv[0]).name in ("alloc", "__main__.py") else " ".join(sys.argv),
    }


def _version(name: str) -> str | None:
    """The installed version of package ``name``, or None."""
    import importlib.metadata

    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def _source_commit() -> str | None:
    """The git commit of a source checkout of alloc itself (an installed copy has none: None)."""
    import subprocess

    here = Path(__file__).resolve().parents[2]
    if not (here / ".git").exists():
        return None
    try:
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return (out.stdout.strip() or None) if out.returncode == 0 else None


def _cpu_name() -> str:
    """The CPU's model name (``/proc/cpuinfo`` where there is one), else what :mod:`platform` says."""
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return cpu
