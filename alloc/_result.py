"""The convention every alloc result follows: :class:`Result`, its null policy and the status vocabulary.

Every result type of the package (the answers of ``solve_rays``,
``direct_allocation``, ``allocate``, ``coverage``, ``compare_allocators``,
``simulate``, ``trim``, the RMS analysis, its studies, failures and
uncertainty, the design study, the verification harness) is a frozen
dataclass built on :class:`Result`, and so:

- ``to_dict()`` gives the science as JSON-ready values (nested dicts, lists,
  ``str``, ``bool``, ``int``, ``float``, ``None``) under one **null policy**:
  a value that is missing or undefined is ``None`` (never NaN, 0 or a
  sentinel number); ``±inf`` is a value (an unbounded λ, a lost margin), kept
  as a float.
- wall times sit **beside** the science: they are the fields named in
  ``_timing_fields``, left out of the science and given under one
  ``"timings"`` key (seconds) by ``to_dict()`` and :attr:`Result.timings`;
  two runs of the same computation give the same ``to_dict(timings=False)``.
- ``to_npz(file)`` writes the arrays with ``numpy.savez_compressed`` (no
  pickles; strings as unicode arrays), to a path or a binary file object.
- ``repr()`` is a one-line summary of the headline numbers
  (``_summary_fields``), never a dump of the arrays.
- per-item status words come from one vocabulary, :data:`STATUS_MEANINGS`:
  no word has two meanings anywhere in the package.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import IO, ClassVar

import numpy as np

__all__ = ["STATUS_MEANINGS", "Result", "jsonable"]

#: Every status word a result of the package uses, with its one meaning.  The per-kind tuples
#: (:data:`alloc.rays.lp.STATUSES`, :data:`alloc.allocation.result.STATUSES`,
#: :data:`alloc.aircraft.trim.TRIM_STATUSES`, :data:`alloc.controllability.verdicts.VERDICT_VALUES`,
#: the ``"scaled"`` outcome of direct allocation) are subsets of it.
STATUS_MEANINGS: dict[str, str] = {
    # one solve (a ray's LP or geometric answer)
    "optimal": "the solve succeeded and its answer passed its check",
    "infeasible": "the solver proved the problem has no solution",
    "unbounded": "the solver found the objective unbounded",
    "check_failed": "an answer was returned but failed its recomputed optimality or feasibility check",
    "failed": "no valid answer was produced (the solver failed, or the arithmetic overflowed)",
    # one demand of an allocator
    "met": "the command produces the demand within the stated moment tolerance",
    "unmet": "the command is valid but misses the demand by more than the tolerance",
    "max_iter": "an iterative method stopped at its iteration limit",
    "scaled": "the demand lies outside the attainable set and was produced scaled back along its ray",
    # one trim
    "converged": "the trim solve converged within the effector limits",
    "exceeds_limits": "the trim solve converged outside the effector limits",
    "negative_thrust": "the trim solve converged to a negative rotor thrust",
    "not_converged": "the trim solve did not converge",
    # one verdict
    "yes": "the verdict's criterion is proved (exact, certified) or holds on every sample (sampled)",
    "no": "the verdict's criterion is disproved (a witness is given)",
    "undecided": "part of the verdict's evidence is missing, undefined or failed",
}


def jsonable(value: object) -> object:
    """``value`` as JSON-ready data under the null policy.

    Parameters
    ----------
    value : object
        A :class:`Result`, dict, list, tuple, ndarray, numpy scalar, float,
        int, bool, str or None (nested freely).

    Returns
    -------
    object
        The same structure of dicts (keys as ``str``), lists and Python
        scalars; NaN becomes ``None`` (missing), ``±inf`` stays a float, a
        nested :class:`Result` becomes its ``to_dict()``.

    Raises
    ------
    TypeError
        For any other type (named in the message).
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, float):
        return None if math.isnan(value) else value
    if isinstance(value, int):
        return value
    if isinstance(value, Result):
        return value.to_dict()
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    raise TypeError(f"cannot write {type(value).__name__} in a result's dictionary")


def _short(value: object) -> str:
    """A few characters for one summary value: arrays by shape, floats to 6 significant digits."""
    if isinstance(value, np.ndarray):
        return f"<{value.dtype.kind} array {value.shape}>"
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    if isinstance(value, (np.integer, np.bool_)):
        return repr(value.item())
    if isinstance(value, Result):
        return type(value).__name__
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class Result:
    """Base of every result: ``to_dict``, ``timings``, ``to_npz`` and a summary ``repr``.

    Subclasses are frozen dataclasses declared with ``repr=False`` (so the
    summary repr of this class stays) and set:

    ``_timing_fields``
        Names of the fields holding wall times in seconds (a float, an array
        or a dict of floats); they are reported by :attr:`timings` and never
        inside the science.
    ``_summary_fields``
        Names of the attributes (fields or properties) shown by ``repr``.

    They may override :meth:`_science` (the JSON-ready science, default: every
    field but the timings, under :func:`jsonable`) and :meth:`_arrays` (what
    :meth:`to_npz` writes, default: every field but the timings that is an
    array or a scalar, and the timings as ``timings_<name>``).
    """

    _timing_fields: ClassVar[tuple[str, ...]] = ()
    _summary_fields: ClassVar[tuple[str, ...]] = ()

    def _science(self) -> dict[str, object]:
        """The science as a dictionary (values need not be JSON-ready yet: :meth:`to_dict` applies :func:`jsonable`)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in self._timing_fields}

    @property
    def timings(self) -> dict[str, object]:
        """Wall times of the computation in seconds, by name (floats, or lists for per-item times)."""
        out: dict[str, object] = {}
        for name in self._timing_fields:
            value = getattr(self, name)
            if isinstance(value, dict):
                out.update({str(k): jsonable(v) for k, v in value.items()})
            elif value is not None:
                out[name] = jsonable(value)
        return out

    def to_dict(self, *, timings: bool = True) -> dict[str, object]:
        """JSON-ready dictionary: the science, then ``"timings"`` (when the result has any and ``timings`` is True).

        Parameters
        ----------
        timings : bool
            Include the wall times under ``"timings"`` (default True); False
            gives what two runs of the same computation share exactly.

        Returns
        -------
        dict
            Values are dicts, lists, ``str``, ``bool``, ``int``, ``float``
            or ``None`` (missing); see :func:`jsonable`.
        """
        out = jsonable(self._science())
        assert isinstance(out, dict)
        if timings and self._timing_fields:
            out["timings"] = self.timings
        return out

    def _arrays(self) -> dict[str, np.ndarray]:
        """Arrays written by :meth:`to_npz`, by name."""
        out: dict[str, np.ndarray] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in self._timing_fields:
                continue
            if isinstance(value, np.ndarray):
                out[f.name] = value.astype(str) if value.dtype.kind in "OU" else value
            elif isinstance(value, (bool, int, float, str, np.generic)):
                out[f.name] = np.array(value)
        for name, value in self.timings.items():
            if isinstance(value, (int, float, list)):
                out[f"timings_{name}"] = np.asarray(value, dtype=float)
        return out

    def to_npz(self, file: str | os.PathLike[str] | IO[bytes]) -> None:
        """Write the result's arrays to an ``.npz`` file (``numpy.savez_compressed``; no pickles needed to read it).

        Parameters
        ----------
        file : str, path-like or binary file object
            Where to write; a path is written as given (no ``.npz`` added).
        """
        arrays = self._arrays()
        if isinstance(file, (str, os.PathLike)):
            with open(file, "wb") as fh:
                np.savez_compressed(fh, **arrays)
        else:
            np.savez_compressed(file, **arrays)

    def _headline(self) -> dict[str, object]:
        """The headline values shown by ``repr``, by name."""
        return {name: getattr(self, name) for name in self._summary_fields}

    def __repr__(self) -> str:
        items = ", ".join(f"{k}={_short(v)}" for k, v in self._headline().items())
        return f"{type(self).__name__}({items})"
