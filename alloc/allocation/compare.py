"""Side-by-side comparison of allocators on one set: :func:`compare_allocators`.

For each allocator: the share of the AMS it reaches (:func:`coverage`), the
moment error on demands drawn uniformly inside the AMS (direct allocation:
0 to rounding) and on demands outside it, the number of commands beyond the
limits (must be 0), and the time per demand (median over repeats of one
vectorised batch).  Sections of each reachable set through the origin in the
channel-pair planes are kept for :func:`alloc.allocation.figure.plot_compare`.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .._result import Result
from .._validate import as_count
from ..errors import AllocError, InputError
from ..geometry.ams import AttainableMomentSet
from ..geometry.directions import uniform_directions
from ..rays import boundary_scale
from .allocate import Prepared, default_tol
from .coverage import CoverageResult, coverage, reach_scale
from .registry import ALLOCATORS, WLS_PRESET_GAMMA, check_method, resolve_options

if TYPE_CHECKING:
    from matplotlib.figure import FigureBase

__all__ = [
    "DEFAULT_METHODS",
    "OUTSIDE_FACTORS",
    "PRESETS",
    "WLS_PRESET_GAMMA",
    "AllocatorComparison",
    "AllocatorSpec",
    "CompareResult",
    "allocator_spec",
    "check_size",
    "compare_allocators",
    "compare_bytes",
    "uniform_inside",
]

#: Demands outside the AMS are ``s * lambda(d) * d`` with s uniform in this range.
OUTSIDE_FACTORS: tuple[float, float] = (1.1, 2.0)


@dataclass(frozen=True)
class AllocatorSpec:
    """One allocator to compare: a label, a method name and its options."""

    label: str
    method: str
    options: object = None


#: Named allocators usable without options (the command line's ``--methods``): every registry record's presets.
PRESETS: dict[str, AllocatorSpec] = {
    label: AllocatorSpec(label, record.name, options)
    for record in ALLOCATORS.values()
    for label, options in record.presets
}
#: The default line-up of :func:`compare_allocators` (``"wls-qcat"``, QCAT's gamma = 1e6, on request).
DEFAULT_METHODS: tuple[str, ...] = ("pinv-clip", "pinv-scale", "rpi", "cgi", "wls", "direct")


@dataclass(frozen=True, repr=False)
class AllocatorComparison(Result):
    """The figures of one allocator.

    Attributes
    ----------
    label, method : str
    coverage : CoverageResult
    inside_error_mean, inside_error_max : float
        Moment error on the demands inside the AMS (moment units).
    inside_met_share : float
        Share of the inside demands met within ``tol``.
    outside_error_mean, outside_error_max : float
        Moment error on the demands outside the AMS.
    outside_relative_error_mean : float
        Mean of ``error / ||demand||`` outside.
    limit_violations : int
        Command entries beyond ``[u_min, u_max]`` over both batches (0 expected).
    seconds_per_demand : float
        Median over repeats of (time of the inside batch) / n; a timing,
        under ``"timings"`` in :meth:`to_dict`.
    """

    _timing_fields = ("seconds_per_demand",)
    _summary_fields = ("label", "inside_met_share", "outside_error_mean")

    label: str
    method: str
    coverage: CoverageResult
    inside_error_mean: float
    inside_error_max: float
    inside_met_share: float
    outside_error_mean: float
    outside_error_max: float
    outside_relative_error_mean: float
    limit_violations: int
    seconds_per_demand: float


CSV_HEADER: tuple[str, ...] = (
    "label",
    "method",
    "coverage_ratio",
    "coverage_exact",
    "coverage_standard_error",
    "coverage_directions",
    "inside_error_mean",
    "inside_error_max",
    "inside_met_share",
    "outside_error_mean",
    "outside_error_max",
    "outside_relative_error_mean",
    "limit_violations",
    "seconds_per_demand",
)


@dataclass(frozen=True, repr=False)
class CompareResult(Result):
    """Every allocator's figures on one set, with the demands and the plane sections.

    Attributes
    ----------
    rows : tuple of AllocatorComparison
    k, m : int
    n_demands : int
    seed : int or None
    tol : float
    inside, outside : ndarray, shape (n, k)
        The demands (relative to the origin).
    errors_inside, errors_outside : dict of str to ndarray, shape (n,)
        Per allocator label.
    sections : dict of (int, int) to dict
        Per channel pair (i, j): ``"angles"`` (a,) radians in the (e_i, e_j)
        plane, ``"lam"`` (a,) the AMS boundary scale, ``"rho"`` a dict of
        label to (a,) the reach of each allocator.
    """

    rows: tuple[AllocatorComparison, ...]
    k: int
    m: int
    n_demands: int
    seed: int | None
    tol: float
    inside: np.ndarray
    outside: np.ndarray
    errors_inside: dict[str, np.ndarray] = field(repr=False)
    errors_outside: dict[str, np.ndarray] = field(repr=False)
    sections: dict[tuple[int, int], dict[str, object]] = field(repr=False)

    _summary_fields = ("labels", "k", "m", "n_demands")

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(row.label for row in self.rows)

    def row(self, label: str) -> AllocatorComparison:
        """The row of one allocator by label."""
        for r in self.rows:
            if r.label == label:
                return r
        raise InputError(f"no allocator {label!r} in this comparison; have: {', '.join(self.labels)}")

    def _science(self) -> dict[str, object]:
        """The summary (per-demand arrays are in :meth:`to_npz`)."""
        return {
            "k": self.k,
            "m": self.m,
            "n_demands": self.n_demands,
            "seed": self.seed,
            "tol": self.tol,
            "outside_factors": list(OUTSIDE_FACTORS),
            "allocators": [r.to_dict() for r in self.rows],
        }

    def to_csv_rows(self) -> list[list[object]]:
        """One header row and one row per allocator, for ``csv.writer``."""
        out: list[list[object]] = [list(CSV_HEADER)]
        for r in self.rows:
            c = r.coverage
            out.append(
                [
                    r.label,
                    r.method,
                    c.ratio,
                    c.exact,
                    c.standard_error,
                    c.n,
                    r.inside_error_mean,
                    r.inside_error_max,
                    r.inside_met_share,
                    r.outside_error_mean,
                    r.outside_error_max,
                    r.outside_relative_error_mean,
                    r.limit_violations,
                    r.seconds_per_demand,
                ]
            )
        return out

    def _arrays(self) -> dict[str, np.ndarray]:
        """The demands, per-allocator errors and sections, by name."""
        arrays: dict[str, np.ndarray] = {"inside": self.inside, "outside": self.outside}
        for label in self.labels:
            arrays[f"error_inside/{label}"] = self.errors_inside[label]
            arrays[f"error_outside/{label}"] = self.errors_outside[label]
        for (i, j), sec in self.sections.items():
            arrays[f"section_{i}_{j}/angles"] = sec["angles"]
            arrays[f"section_{i}_{j}/lam"] = sec["lam"]
            for label, rho in sec["rho"].items():
                arrays[f"section_{i}_{j}/rho/{label}"] = rho
        return arrays

    def plot(self, ams: AttainableMomentSet, *, channels: Sequence[str] | None = None, title: str | None = None, fig: FigureBase | None = None) -> FigureBase:
        """Each allocator's reach against the AMS section in every channel-pair plane (:func:`alloc.plots.draw_compare`).

        Parameters
        ----------
        ams : AttainableMomentSet
            The set the comparison ran on (the result keeps its sections, not the set).
        channels : sequence of str, optional
            Axis names (``x1, x2, ...`` when None).
        title : str, optional
        fig : matplotlib.figure.Figure or SubFigure, optional
            Where to draw (a new Figure when None).

        Returns
        -------
        matplotlib.figure.FigureBase
            The figure drawn on (``fig``, or a new Figure on matplotlib's
            object API: the user's pyplot backend is not touched).
        """
        from ..plots import draw_compare

        return draw_compare(self, ams, channels=channels, title=title, fig=fig)


def uniform_inside(ams: AttainableMomentSet, n: int, rng: np.random.Generator) -> np.ndarray:
    """n demands uniformly distributed in the AMS ``ams`` (rejection from its bounding box, draws from ``rng``), relative to the origin.

    Returns
    -------
    ndarray, shape (n, k)
    """
    k = ams.k
    eye = np.eye(k)
    upper = ams.support(eye)
    lower = -ams.support(-eye)
    out: list[np.ndarray] = []
    have = 0
    batch = max(1024, 4 * n)
    for _ in range(10_000):
        x = rng.uniform(lower, upper, size=(batch, k))
        keep = x[ams.contains(x, tol=0.0)]
        out.append(keep)
        have += keep.shape[0]
        if have >= n:
            break
    else:  # pragma: no cover - only for absurdly thin sets
        raise InputError("could not draw demands inside the set by rejection (the set is too thin in its bounding box)")
    return np.concatenate(out)[:n] - ams.origin


def allocator_spec(label: str, name: str, options: Mapping[str, object] | None = None) -> AllocatorSpec:
    """An :class:`AllocatorSpec` from a preset label or a registry method name, with options over it.

    Parameters
    ----------
    label : str
        The row's label in the comparison.
    name : str
        A preset label (:data:`PRESETS`, e.g. ``"wls"``, ``"pinv-clip"``): its
        method, with its options as the base; or a method name of
        :data:`alloc.allocation.registry.ALLOCATORS` (e.g. ``"daisy"``): that
        method with its default options.
    options : mapping of str to object, optional
        Option names of the method to values; they replace the preset's.
        Unknown names are an error naming the method and the option.

    Returns
    -------
    AllocatorSpec

    Raises
    ------
    UnknownMethodError
        ``name`` is neither a preset nor a method.
    InputError
        An option the method does not have (the message names both).
    """
    if isinstance(name, str) and name in PRESETS:
        base = PRESETS[name]
        method, base_options = base.method, base.options
    else:
        method, base_options = check_method(name).name, None
    given = dict(options or {})
    if not given:
        return AllocatorSpec(label, method, base_options)
    merged: dict[str, object] = {}
    if base_options is not None:
        merged = {f.name: getattr(base_options, f.name) for f in dataclasses.fields(base_options)}
    merged.update(given)
    return AllocatorSpec(label, method, resolve_options(method, merged))


def _specs(methods: Sequence[object]) -> list[AllocatorSpec]:
    if isinstance(methods, (str, bytes)):
        methods = [methods]
    specs: list[AllocatorSpec] = []
    for item in methods:
        if isinstance(item, AllocatorSpec):
            check_method(item.method)
            specs.append(item)
        elif isinstance(item, str) and item in PRESETS:
            specs.append(PRESETS[item])
        elif isinstance(item, str) and item in ALLOCATORS:
            specs.append(AllocatorSpec(item, item))
        else:
            raise InputError(
                f"unknown allocator {item!r}; expected an AllocatorSpec, a method of the registry "
                f"({', '.join(ALLOCATORS)}) or a preset ({', '.join(PRESETS)})"
            )
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise InputError(f"allocator labels must be unique; got {', '.join(labels)}")
    if not specs:
        raise InputError("methods is empty; expected at least one allocator")
    return specs


def _prepared(ams: AttainableMomentSet, spec: AllocatorSpec) -> Prepared:
    """The spec's method checked against ``ams``; a refusal names the label and the method."""
    try:
        return Prepared(ams, spec.method, spec.options)
    except AllocError as exc:
        named = spec.label if spec.label == spec.method else f"{spec.label} (method {spec.method!r})"
        raise type(exc)(f"allocator {named}: {exc}") from None


#: Buffers of a comparison that do not grow with its counts (chunked kernels, the section rays, the set) [B].
COMPARE_FIXED_BYTES = 32e6


def compare_bytes(k: int, m: int, n_demands: int, n_directions: int, n_allocators: int) -> tuple[float, float]:
    """Estimated peak bytes of :func:`compare_allocators`: per demand and per coverage direction.

    One allocator runs at a time; its batch holds, per demand, the commands,
    the moments and the least-squares work arrays (WLS and its kin keep a
    (k + m) x m system per demand): about ``5 (k + m) m + 4 (k + m)`` floats;
    each λ of a batch scores every facet (``6 F`` floats, F = 2 C(m, k-1));
    the comparison itself keeps the demands, directions and λ (``10 k``) and
    two error arrays per allocator.  A coverage direction is
    ``POINTS_PER_DIRECTION`` points of about ``2 (k + m) m + 4 (k + m)``
    floats each.  With :data:`COMPARE_FIXED_BYTES` an upper bound of
    tracemalloc's peak on the built-in sets and a random 4 x 12 set, the
    counted part within 8 times the peak (tested).

    Parameters
    ----------
    k, m : int
        The set's channels and effectors.
    n_demands, n_directions, n_allocators : int
        As :func:`compare_allocators` takes them.

    Returns
    -------
    per_demand, per_direction : float
        Bytes [B].
    """
    from math import comb

    from .coverage import POINTS_PER_DIRECTION

    facets = 2 * comb(m, k - 1)  # a generic zonotope's: each λ of a batch scores every facet
    solve = 8.0 * (5 * (k + m) * m + 4 * (k + m))
    per_demand = solve + 8.0 * (6 * facets + 10 * k + 2 * n_allocators)
    per_point = 8.0 * (2 * (k + m) * m + 4 * (k + m))  # coverage solves its points in batches of one size
    return per_demand, POINTS_PER_DIRECTION * per_point


def check_size(ams: AttainableMomentSet, n_demands: int, n_directions: int, n_allocators: int) -> None:
    """Refuse a comparison whose arrays would not fit in memory, before any work (:func:`compare_bytes`).

    Parameters
    ----------
    ams : AttainableMomentSet
    n_demands, n_directions, n_allocators : int
        As :func:`compare_allocators` takes them.

    Raises
    ------
    InputError
        Naming the request, its estimate and the memory available.
    """
    from ..runtime.memory import MEMORY_FRACTION, available_memory

    per_demand, per_direction = compare_bytes(ams.k, ams.m, n_demands, n_directions, n_allocators)
    need = COMPARE_FIXED_BYTES + n_demands * per_demand + n_directions * per_direction
    have = available_memory()
    if need > MEMORY_FRACTION * have:
        raise InputError(
            f"{n_demands:,} demands and {n_directions:,} coverage directions need about {need / 1e9:.3g} GB of memory "
            f"({per_demand:.4g} bytes per demand, {per_direction:.4g} per direction), more than half of the "
            f"{have / 1e9:.3g} GB available here: ask for fewer demands or directions"
        )


def compare_allocators(
    ams: AttainableMomentSet,
    *,
    methods: Sequence[object] = DEFAULT_METHODS,
    n_demands: int = 10_000,
    seed: int | None = 0,
    n_directions: int = 2000,
    repeats: int = 5,
    n_angles: int = 181,
    tol: float | None = None,
) -> CompareResult:
    """Compare allocators on one set.

    Parameters
    ----------
    ams : AttainableMomentSet
        Full-dimensional set.
    methods : sequence of str or AllocatorSpec
        Preset names (:data:`PRESETS`), method names of the registry (with
        their default options) or specs with options (:func:`allocator_spec`);
        default :data:`DEFAULT_METHODS`.  Every method is checked against
        ``ams`` before any work; a refusal names the allocator and its method.
    n_demands : int
        Demands drawn uniformly inside the AMS, and as many outside it
        (``s lambda(d) d``, s uniform in :data:`OUTSIDE_FACTORS`).
    seed : int, optional
        Seed of every draw (demands, coverage directions).
    n_directions : int
        Directions of the Monte-Carlo coverage estimates.
    repeats : int
        Timed repetitions of the inside batch (median reported).
    n_angles : int
        Directions per channel-pair section.
    tol : float, optional
        Moment error counted as met (default ``1e-6 * ams.size``).

    Returns
    -------
    CompareResult
    """
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    specs = _specs(methods)
    prepared_all = [_prepared(ams, spec) for spec in specs]  # every refusal before any work
    n = as_count(n_demands, "n_demands", minimum=1)
    n_dir = as_count(n_directions, "n_directions", minimum=2)
    reps = as_count(repeats, "repeats", minimum=1)
    n_ang = as_count(n_angles, "n_angles", minimum=8)
    check_size(ams, n, n_dir, len(specs))  # before any work
    tol_value = default_tol(ams, tol)
    rng = np.random.default_rng(seed)
    inside = uniform_inside(ams, n, rng)
    dirs = uniform_directions(n, ams.k, seed=rng)
    lam = boundary_scale(ams, dirs)
    outside = dirs * (lam * rng.uniform(*OUTSIDE_FACTORS, size=n))[:, None]
    norms_out = np.linalg.norm(outside, axis=1)

    pairs = list(itertools.combinations(range(ams.k), 2))[:6]
    angles = np.linspace(0.0, 2.0 * np.pi, n_ang)
    sections: dict[tuple[int, int], dict[str, object]] = {}
    for i, j in pairs:
        plane = np.zeros((n_ang, ams.k))
        plane[:, i] = np.cos(angles)
        plane[:, j] = np.sin(angles)
        sections[(i, j)] = {"angles": angles, "lam": boundary_scale(ams, plane), "rho": {}, "_dirs": plane}

    rows: list[AllocatorComparison] = []
    errors_inside: dict[str, np.ndarray] = {}
    errors_outside: dict[str, np.ndarray] = {}
    for spec, prepared in zip(specs, prepared_all):
        times = []
        for _ in range(reps):
            t0 = time.perf_counter()
            res_in = prepared.solve(inside)
            times.append(time.perf_counter() - t0)
        res_out = prepared.solve(outside)
        err_in = np.linalg.norm(res_in.u @ ams.B.T - ams.origin - inside, axis=1)
        err_out = np.linalg.norm(res_out.u @ ams.B.T - ams.origin - outside, axis=1)
        violations = sum(
            int(np.count_nonzero((r.u < ams.u_min) | (r.u > ams.u_max))) for r in (res_in, res_out)
        )
        cov = coverage(
            ams, spec.method, options=spec.options, label=spec.label, n_directions=n_dir, seed=seed, tol=tol_value
        )
        for sec in sections.values():
            rho, _ = reach_scale(ams, sec["_dirs"], spec.method, options=spec.options, tol=tol_value)
            sec["rho"][spec.label] = rho
        errors_inside[spec.label] = err_in
        errors_outside[spec.label] = err_out
        rows.append(
            AllocatorComparison(
                label=spec.label,
                method=spec.method,
                coverage=cov,
                inside_error_mean=float(np.mean(err_in)),
                inside_error_max=float(np.max(err_in)),
                inside_met_share=float(np.mean((err_in <= tol_value) & (res_in.flag == ""))),
                outside_error_mean=float(np.mean(err_out)),
                outside_error_max=float(np.max(err_out)),
                outside_relative_error_mean=float(np.mean(err_out / norms_out)),
                limit_violations=violations,
                seconds_per_demand=float(np.median(times)) / n,
            )
        )
    for sec in sections.values():
        del sec["_dirs"]
    return CompareResult(
        rows=tuple(rows),
        k=ams.k,
        m=ams.m,
        n_demands=n,
        seed=seed,
        tol=tol_value,
        inside=inside,
        outside=outside,
        errors_inside=errors_inside,
        errors_outside=errors_outside,
        sections=sections,
    )
