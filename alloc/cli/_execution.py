"""Where a command's long work runs (the executor of a sweep) and how its progress shows (one stage at a time)."""

from __future__ import annotations

__all__ = ["stage", "sweep_executor"]


def sweep_executor(kind: str, workers: int | None, scheduler: str | None):
    """The executor of a sweep command: process pools run one BLAS thread per worker (see make_executor).

    Parameters
    ----------
    kind : str
        ``--executor``: serial, process or dask.
    workers : int or None
        ``--workers`` (None: the executor's default).
    scheduler : str or None
        ``--scheduler`` (Dask only).
    """
    from ..runtime.executor import make_executor

    return make_executor(kind, workers=workers, scheduler=scheduler, single_threaded_blas=kind == "process")


def stage(desc: str, total: int | None, *, unit: str, quiet: bool):
    """A :class:`~alloc.runtime.progress.Stage` for one long stage of a command (nothing under ``--quiet``).

    Parameters
    ----------
    desc : str
        What the stage does (``"LP solves"``, ``"Monte Carlo samples"``).
    total : int or None
        Units the stage will do.
    unit : str
        One unit, singular (``"LP"``, ``"sample"``).
    quiet : bool
        The command's ``--quiet``.
    """
    from ..runtime.progress import Stage

    return Stage(desc, total, unit=unit, quiet=quiet)
