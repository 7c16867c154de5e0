"""Solver verification: every ray method against a reference LP on many directions, accuracy and timing.

The paper's version (Zhang et al. 2021, section 5.2, figures 9 and 10) compares
its intersection solver with an LP on 10,000 random directions.  Here every
method is compared with the reference (``"lp:highs"`` by default) on the same
seeded directions:

* accuracy: the relative disagreement ``|λ - λ_ref| / |λ_ref|`` per direction
  (absolute where ``λ_ref`` is zero up to rounding), its maximum, median and
  99th percentile, and every direction over the method's tolerance;
* timing: the batch time (LP methods: one LP per direction, timed per call;
  geometric methods: one vectorised call, plus single-direction calls on a
  sample so the per-case histogram compares like with like), and speed-ups
  against ``"scipy"`` and against the fastest LP, measured in the same run.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .._result import Result
from .._validate import as_directions
from ..errors import InputError
from ..geometry.ams import AttainableMomentSet
from ..geometry.directions import uniform_directions
from ..geometry.kernels import kernel_backend, load_compiled
from . import exact, lp
from .methods import EXACT_TOL, get_method
from .solve import ALL_METHODS, available_methods, check_method, solve_rays

if TYPE_CHECKING:
    from matplotlib.figure import FigureBase

__all__ = ["MethodReport", "VerifyReport", "check_size", "default_tolerance", "relative_error", "select_methods", "verify"]

__all__ += ["EXACT_TOL"]


def check_size(ams: AttainableMomentSet, n_directions: object) -> None:
    """Refuse a verification whose per-direction arrays would not fit in memory (before any stage starts).

    Parameters
    ----------
    ams : AttainableMomentSet
    n_directions : int
        Directions asked for; anything but an integer is left to the direction check.
    """
    from ..runtime.memory import require_memory

    if isinstance(n_directions, (int, np.integer)) and not isinstance(n_directions, bool):
        require_memory(f"{n_directions:,} directions", n_directions, 64 * (ams.k + ams.m) + 400, advice="ask for fewer directions")


#: Differences below this fraction of ``size / |d|`` are rounding (see :func:`verify`).
ROUNDING_FLOOR = exact.ROUNDING_FLOOR


def default_tolerance(method: str) -> float:
    """Relative agreement expected of ``method`` against an exact reference (from the method table)."""
    return get_method(method).tolerance


def relative_error(scale: np.ndarray, reference: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """``|scale - reference| / max(|reference|, floor)``; NaN where either value is NaN.

    Parameters
    ----------
    scale, reference : ndarray, shape (n,)
    floor : ndarray, shape (n,)
        The smallest λ that is not rounding noise for each direction
        (``1e-12 * size / |d|``), so λ = 0 answers compare absolutely.
    """
    with np.errstate(invalid="ignore"):
        return np.abs(scale - reference) / np.maximum(np.abs(reference), floor)


@dataclass(frozen=True, repr=False)
class MethodReport(Result):
    """Accuracy and timing of one method in a verification run.

    Attributes
    ----------
    method : str
    scale : ndarray, shape (n,)
        λ per direction.
    status : ndarray of str, shape (n,)
    rel_err : ndarray, shape (n,)
        Relative disagreement with the reference (NaN where either failed).
    tolerance : float
        Agreement expected of this method.
    total_s : float
        Wall time for all n directions: LP methods build their model and
        solve one LP per direction; geometric methods make one vectorised
        call on a fresh copy of the set, precomputation (triangles, qhull
        facets) included, median of ``repeats`` such calls.
    batch_s : float
        Median of repeated vectorised calls once precomputed (geometric), or
        the sum of the per-call solve times (LP).
    per_call_s : ndarray
        Time of each single-direction call: every LP solve, or a sample of
        single-direction calls of a geometric method.
    speedup_vs_scipy : float
        ``total_s`` of the ``"scipy"`` method over this method's, measured in
        the same run (NaN when scipy was not run).
    speedup_vs_fastest_lp : float
        ``total_s`` of the fastest LP method of the run over this method's
        (NaN when no LP method was run).
    single_speedup_vs_scipy : float
        Median single-call time of ``"scipy"`` over this method's median
        ``per_call_s`` (NaN when scipy was not run).
    reference_proved : ndarray of bool, shape (n,), or None
        Where the reference's own answer is proved (status ``"optimal"``);
        elsewhere the truth is unknown and this method is not blamed
        (:attr:`over_tol`).  None for the reference itself (its own failures
        count against it).
    """

    _summary_fields = ("method", "max_rel_err", "tolerance", "total_s")

    method: str
    scale: np.ndarray
    status: np.ndarray
    rel_err: np.ndarray
    tolerance: float
    total_s: float
    batch_s: float
    per_call_s: np.ndarray
    speedup_vs_scipy: float = float("nan")
    speedup_vs_fastest_lp: float = float("nan")
    single_speedup_vs_scipy: float = float("nan")
    reference_proved: np.ndarray | None = None

    @property
    def is_lp(self) -> bool:
        return get_method(self.method).is_lp

    @property
    def over_tol(self) -> np.ndarray:
        """Indices of directions whose disagreement exceeds the tolerance or that failed, where the reference is proved."""
        bad = ~(self.rel_err <= self.tolerance)
        if self.reference_proved is not None:
            bad &= self.reference_proved
        return np.flatnonzero(bad)

    @property
    def unknown(self) -> np.ndarray:
        """Indices of directions where the reference's own answer is not proved (nothing to compare with)."""
        if self.reference_proved is None:
            return np.zeros(0, dtype=np.intp)
        return np.flatnonzero(~self.reference_proved)

    def _stat(self, fn: Callable[[np.ndarray], float]) -> float:
        finite = self.rel_err[np.isfinite(self.rel_err)]
        return float(fn(finite)) if finite.size else float("nan")

    @property
    def max_rel_err(self) -> float:
        """Largest relative disagreement (inf if any direction failed where the reference is proved)."""
        known = self.rel_err if self.reference_proved is None else self.rel_err[self.reference_proved]
        return float("inf") if np.any(np.isnan(known)) else self._stat(np.max)

    @property
    def median_rel_err(self) -> float:
        return self._stat(np.median)

    @property
    def p99_rel_err(self) -> float:
        return self._stat(lambda x: np.percentile(x, 99))

    @property
    def per_direction_s(self) -> float:
        """Total time divided by the number of directions."""
        return self.total_s / self.scale.size

    def summary(self) -> dict[str, object]:
        """The JSON-ready numbers of this method."""
        return {
            "max_rel_err": self.max_rel_err,
            "median_rel_err": self.median_rel_err,
            "p99_rel_err": self.p99_rel_err,
            "tolerance": self.tolerance,
            "n_over_tol": int(self.over_tol.size),
            "n_failed": int(np.count_nonzero(self.status != "optimal")),
            "total_s": self.total_s,
            "batch_s": self.batch_s,
            "batch_per_direction_s": self.per_direction_s,
            "per_direction_s": {
                "median": float(np.median(self.per_call_s)),
                "p95": float(np.percentile(self.per_call_s, 95)),
                "n_calls": int(self.per_call_s.size),
                "kind": "one LP per call" if self.is_lp else "single-direction calls on a sample",
            },
            "speedup_vs_scipy": self.speedup_vs_scipy,
            "single_call_speedup_vs_scipy": self.single_speedup_vs_scipy,
            "speedup_vs_fastest_lp": self.speedup_vs_fastest_lp,
        }


@dataclass(frozen=True, repr=False)
class VerifyReport(Result):
    """All methods of one verification run on one set.

    Attributes
    ----------
    ams : AttainableMomentSet
    directions : ndarray, shape (n, k)
    seed : int or None
        Seed of the random directions (None when they came from the caller).
    reference : str
    methods : dict of str to MethodReport
    left_out : dict of str to str
        Methods of the default selection that were not run, each with why
        (it does not apply to this set, e.g. ``triangles`` needs k = 3, or its
        package is not installed); empty when the caller chose the methods.
    """

    _summary_fields = ("n_directions", "reference", "method_names")

    ams: AttainableMomentSet
    directions: np.ndarray
    seed: int | None
    reference: str
    methods: dict[str, MethodReport] = field(default_factory=dict)
    left_out: dict[str, str] = field(default_factory=dict)

    @property
    def n_directions(self) -> int:
        return int(self.directions.shape[0])

    @property
    def method_names(self) -> tuple[str, ...]:
        """The methods run, in run order."""
        return tuple(self.methods)

    def to_dict(self, source: str = "") -> dict[str, object]:
        """JSON-ready report (``verify.json``): the set, every method's summary, every disagreement, notes.

        ``source`` says where the set came from (a file, a plant).
        """
        ams = self.ams
        return {
            "n_directions": self.n_directions,
            "seed": self.seed,
            "reference": self.reference,
            "set": ams.to_dict() | {"source": source, "k": ams.k, "m": ams.m, "n_facets": ams.n_facets},
            "methods": {name: rep.summary() for name, rep in self.methods.items()},
            "disagreements": self.disagreements(),
            "left_out": dict(self.left_out),
            "notes": {
                "rel_err": "|λ - λ_ref| / max(|λ_ref|, 1e-12 size/|d| / tolerance), per direction: a method agrees when "
                "|λ - λ_ref| <= max(tolerance |λ_ref|, 1e-12 size/|d|), the second term the solvers' rounding near λ = 0",
                "total_s": "wall time for all directions: LP methods build their model and solve one LP per direction; "
                "geometric methods make one vectorised call on a fresh set (precomputation included), median of 3",
                "speedup_vs_scipy": "scipy total_s / method total_s, measured in this run",
                "left_out": "methods of the default selection not run on this set, with the reason",
            },
        }

    def _arrays(self) -> dict[str, np.ndarray]:
        """The directions and each method's λ, disagreement and call times (``verify.npz``; ``:`` in names becomes ``_``).

        Returns
        -------
        dict of str to ndarray
            ``directions`` and, per method, ``scale_<method>``,
            ``rel_err_<method>`` and ``per_call_s_<method>``.
        """
        arrays = {"directions": self.directions}
        arrays |= {f"scale_{name}": rep.scale for name, rep in self.methods.items()}
        arrays |= {f"rel_err_{name}": rep.rel_err for name, rep in self.methods.items()}
        arrays |= {f"per_call_s_{name}": rep.per_call_s for name, rep in self.methods.items()}
        return {k.replace(":", "_"): v for k, v in arrays.items()}

    def disagreements(self, limit: int | None = None) -> list[dict[str, object]]:
        """Every direction over tolerance, each with both values (normally none).

        Parameters
        ----------
        limit : int, optional
            At most this many directions per method (the first ones); None lists all.

        Returns
        -------
        list of dict
            Per method and direction: ``method``, ``index``, ``direction``,
            ``scale``, ``reference_scale``, ``rel_err`` and ``status``.
        """
        ref = self.methods[self.reference].scale
        out = []
        for name, rep in self.methods.items():
            for i in rep.over_tol[:limit]:
                out.append(
                    {
                        "method": name,
                        "index": int(i),
                        "direction": self.directions[i].tolist(),
                        "scale": float(rep.scale[i]),
                        "reference_scale": float(ref[i]),
                        "rel_err": float(rep.rel_err[i]),
                        "status": str(rep.status[i]),
                    }
                )
        return out

    def plot(self, *, figure: str = "scale", title: str | None = None, fig: FigureBase | None = None) -> FigureBase:
        """One of the run's three figures (:func:`alloc.plots.draw_verify`): ``"scale"`` λ agreement, ``"time"`` call times, ``"error"`` disagreements.

        Parameters
        ----------
        figure : {"scale", "time", "error"}
        title : str, optional
        fig : matplotlib.figure.Figure or SubFigure, optional
            Where to draw (a new Figure when None).

        Returns
        -------
        matplotlib.figure.FigureBase
            The figure drawn on (``fig``, or a new Figure on matplotlib's
            object API: the user's pyplot backend is not touched).
        """
        from ..plots import draw_verify

        return draw_verify(self, figure=figure, title=title, fig=fig)


def _time_geometric(
    ams: AttainableMomentSet, d: np.ndarray, method: str, *, repeats: int, single_calls: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, float, float, np.ndarray]:
    """λ, status, median full-call time (precomputation included), median warm batch time, single-call times."""
    clock = time.perf_counter
    totals = []
    for _ in range(repeats):
        fresh = AttainableMomentSet(ams.B, ams.u_min, ams.u_max, origin=ams.origin)  # nothing precomputed
        t0 = clock()
        res = solve_rays(fresh, d, method=method)
        totals.append(clock() - t0)
    batches = []
    for _ in range(repeats):
        t0 = clock()
        solve_rays(fresh, d, method=method)
        batches.append(clock() - t0)
    sample = rng.choice(d.shape[0], size=min(single_calls, d.shape[0]), replace=False)
    per_call = np.empty(sample.size)
    for j, i in enumerate(sample):
        row = d[i : i + 1]
        t0 = clock()
        solve_rays(fresh, row, method=method)
        per_call[j] = clock() - t0
    return res.scale, res.status, float(np.median(totals)), float(np.median(batches)), per_call


def select_methods(
    ams: AttainableMomentSet, methods: Sequence[str] | None = None, reference: str = "lp:highs"
) -> tuple[list[str], dict[str, str]]:
    """The methods :func:`verify` runs on ``ams``, in order, and those the default selection leaves out, with why.

    Parameters
    ----------
    ams : AttainableMomentSet
    methods : sequence of str, optional
        The caller's methods; None selects every installed method that
        applies to the set.
    reference : str
        Always run, first.

    Returns
    -------
    order : list of str
        The reference first, then the other methods in the given (or the
        method table's) order.
    left_out : dict of str to str
        With ``methods=None``: each known method not run and the reason (it
        does not apply to this set, e.g. ``triangles`` needs k = 3, or its
        package is not installed).  Empty when the caller chose.

    Raises
    ------
    UnknownMethodError
        An unknown method name.
    InputError
        A chosen method does not apply to the set.
    SolverUnavailableError
        A chosen LP method's package is not installed.
    """
    reference = check_method(reference)
    left_out: dict[str, str] = {}
    if methods is None:
        installed = available_methods()
        chosen = [m for m in installed if get_method(m).applies(ams)]
        for m in ALL_METHODS:
            if m == reference:
                continue
            if m not in installed:
                left_out[m] = "its solver package is not installed"
            elif m not in chosen:
                left_out[m] = str(get_method(m).requirement(ams))
    else:
        chosen = [check_method(m) for m in methods]
        for m in chosen:
            why = get_method(m).requirement(ams)
            if why is not None:
                raise InputError(f"method {m!r} does not apply to this set (k = {ams.k}, rank {ams.rank}): {why}")
    if reference not in chosen:
        chosen.insert(0, reference)
    for m in chosen:
        if get_method(m).is_lp and m not in lp.available_lp_methods():
            lp.make_lp_solver(m, ams)  # raises SolverUnavailableError naming the package
    return [reference] + [m for m in dict.fromkeys(chosen) if m != reference], left_out


def verify(
    ams: AttainableMomentSet,
    *,
    n_directions: int = 10_000,
    seed: int = 0,
    directions: object = None,
    methods: Sequence[str] | None = None,
    reference: str = "lp:highs",
    tolerance: float | None = None,
    repeats: int = 3,
    single_calls: int = 2_000,
    progress: Callable[[int], None] | None = None,
) -> VerifyReport:
    """Compare ray methods with a reference on many directions: accuracy and timing.

    Parameters
    ----------
    ams : AttainableMomentSet
    n_directions : int
        Number of random directions, uniform on the unit sphere of R^k
        (ignored when ``directions`` is given).
    seed : int
        Seed of the random directions and of the single-call sample.
    directions : array_like, shape (n, k), optional
        The caller's own directions instead of random ones.
    methods : sequence of str, optional
        Methods to compare (default: every installed method that applies to
        the set; ``"triangles"`` needs k = 3 and a full-dimensional set).
        The reference is always included.  What the default selection left
        out, and why, is :attr:`VerifyReport.left_out`.
    reference : str
        The method every other is compared with.
    tolerance : float, optional
        One relative tolerance for all methods (default 1e-9 for every
        method: the LP answers are proved to it, Clarabel's included).
    repeats : int
        Repeated vectorised calls of each geometric method (fresh and warm),
        whose medians are ``total_s`` and ``batch_s``.
    single_calls : int
        Size of the sample of single-direction calls per geometric method.
    progress : callable, optional
        Called with the number of LP solves just finished (for a progress bar).

    Returns
    -------
    VerifyReport
    """
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    reference = check_method(reference)
    if directions is None:
        check_size(ams, n_directions)
        d = uniform_directions(n_directions, ams.k, seed=seed)
        used_seed: int | None = seed
    else:
        d = as_directions(directions, ams.k)
        used_seed = None
    order, left_out = select_methods(ams, methods, reference)
    if tolerance is not None and not tolerance > 0:
        raise InputError(f"tolerance must be a positive number; got {tolerance!r}")

    if kernel_backend() == "numba":
        load_compiled()  # time the compiled hrep kernel a long run uses, not the numpy one of a first small call
    rng = np.random.default_rng(seed)
    raw: dict[str, tuple] = {}
    for m in order:
        if not get_method(m).is_lp:
            raw[m] = _time_geometric(ams, d, m, repeats=repeats, single_calls=single_calls, rng=rng)
        else:
            t0 = time.perf_counter()
            res = solve_rays(ams, d, method=m, progress=progress)
            total = time.perf_counter() - t0
            raw[m] = (res.scale, res.status, total, float(np.sum(res.seconds)), res.seconds)

    ref_scale = raw[reference][0]
    # A reference whose own proof failed (any status but "optimal") is unknown there, not truth.
    ref_proved = np.asarray(raw[reference][1]).astype(str) == "optimal"
    if not np.any(np.isfinite(ref_scale)):
        raise InputError(f"the reference {reference} solved none of the {d.shape[0]} directions on this set: nothing to compare with")
    # Below ROUNDING_FLOOR * size / |d| a difference is the solvers' rounding (proved LP answers are exact to about
    # 1e-14 of it): a method agrees when |λ - λ_ref| <= max(tol |λ_ref|, that floor).
    rounding = ROUNDING_FLOOR * ams.size / np.linalg.norm(d, axis=1)
    lp_totals = {m: raw[m][2] for m in order if get_method(m).is_lp}
    fastest_lp = min(lp_totals.values()) if lp_totals else float("nan")
    scipy_total = raw["scipy"][2] if "scipy" in raw else float("nan")
    scipy_call = float(np.median(raw["scipy"][4])) if "scipy" in raw else float("nan")
    reports = {}
    for m in order:
        scale, status, total, batch, per_call = raw[m]
        tol = default_tolerance(m) if tolerance is None else float(tolerance)
        reports[m] = MethodReport(
            method=m,
            scale=scale,
            status=np.asarray(status).astype(str),
            rel_err=relative_error(scale, ref_scale, rounding / tol),
            tolerance=tol,
            total_s=total,
            batch_s=batch,
            per_call_s=per_call,
            speedup_vs_scipy=scipy_total / total,
            speedup_vs_fastest_lp=fastest_lp / total,
            single_speedup_vs_scipy=scipy_call / float(np.median(per_call)),
            reference_proved=None if m == reference else ref_proved,
        )
    return VerifyReport(ams=ams, directions=d, seed=used_seed, reference=reference, methods=reports, left_out=left_out)

