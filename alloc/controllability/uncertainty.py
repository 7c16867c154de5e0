"""Probabilistic controllability: margins under parameter uncertainty (Monte Carlo, quasi-random designs).

The plant file's ``[uncertainty]`` table gives distributions of the mass, a CG
offset, an inertia scale, C_T, C_N and a scale of all aerodynamic
coefficients.  Samples are drawn with ``scipy.stats.qmc`` (Latin hypercube or
scrambled Sobol, seeded) and mapped through each distribution's inverse CDF;
every sample's RMS and AMS are recomputed along the same query directions.
The report gives, per direction, the probability that the margin is
non-negative, and the distribution of the overall metrics with its Monte
Carlo standard error.  A plant without an ``[uncertainty]`` table has nothing
to sample and is refused (:func:`check_uncertain`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy import stats
from scipy.stats import qmc

from .._result import Result
from .._validate import as_count
from ..aircraft.plant import UNCERTAIN_PARAMETERS, Aero, Body, LiftingSurface, Plant
from ..aircraft.trim import AeroModel, default_aero_model
from ..errors import InputError, OriginOutsideError
from ..runtime.executor import MapLike, run_map
from .margins import margin_stats_per_row
from .requirements import Requirements
from .rms import analyse

if TYPE_CHECKING:
    from matplotlib.figure import FigureBase

__all__ = [
    "SAMPLERS",
    "WILSON_Z",
    "MovedCentreAero",
    "ScaledAero",
    "UncertaintyResult",
    "analyse_uncertainty",
    "check_uncertain",
    "perturbed_plant",
    "sample_parameters",
    "wilson_interval",
]

SAMPLERS: tuple[str, ...] = ("lhs", "sobol")


class ScaledAero:
    """An aerodynamic model with every coefficient multiplied by ``scale``."""

    def __init__(self, model: AeroModel, scale: float) -> None:
        self.model = model
        self.scale = float(scale)

    def coefficients(self, alpha_rad: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
        """The wrapped model's coefficients times ``scale``.

        Parameters
        ----------
        alpha_rad : array_like, shape (n,) or scalar
            Angle of attack [rad].
        beta_rad : array_like, shape (n,) or scalar
            Sideslip [rad] in [-π/2, π/2].

        Returns
        -------
        ndarray, shape (n, 6)
            ``C_X, C_Y, C_Z, C_l, C_m, C_n`` (body axes, about the CG).
        """
        return self.scale * self.model.coefficients(alpha_rad, beta_rad)


class MovedCentreAero:
    """Coefficients about a CG moved by ``offset_m`` (body axes) from the model's reference point.

    Moments transfer exactly: ``M' = M - offset × F``, so
    ``C_moment' = C_moment - (offset × C_F) / (s, c̄, s)``.

    Parameters
    ----------
    model : AeroModel
        Coefficients about the reference point (the nominal CG).
    offset_m : array_like, shape (3,)
        Position of the moved CG relative to the reference point, body axes [m].
    aero : Aero
        Gives the reference span ``s`` and chord ``c̄`` of the moment coefficients.
    """

    def __init__(self, model: AeroModel, offset_m: np.ndarray, aero: Aero) -> None:
        self.model = model
        self.offset = np.asarray(offset_m, float)
        self.lengths = np.array([aero.span_m, aero.chord_m, aero.span_m])

    def coefficients(self, alpha_rad: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
        """The wrapped model's coefficients with the moments taken about the moved CG.

        Parameters
        ----------
        alpha_rad : array_like, shape (n,) or scalar
            Angle of attack [rad].
        beta_rad : array_like, shape (n,) or scalar
            Sideslip [rad] in [-π/2, π/2].

        Returns
        -------
        ndarray, shape (n, 6)
            ``C_X, C_Y, C_Z`` unchanged; ``C_l, C_m, C_n`` about the moved CG.
        """
        c = np.array(self.model.coefficients(alpha_rad, beta_rad), dtype=float)
        c[:, 3:] -= np.cross(self.offset, c[:, :3]) / self.lengths
        return c


def _columns(plant: Plant) -> list[tuple[str, int]]:
    """(parameter, component) for every uncertain scalar, in a fixed order."""
    return [(name, j) for name in UNCERTAIN_PARAMETERS if name in plant.uncertainty for j in range(UNCERTAIN_PARAMETERS[name])]


def sample_parameters(plant: Plant, n: int, *, seed: int = 0, sampler: str = "lhs") -> list[dict[str, np.ndarray]]:
    """Draw n parameter sets from the plant's uncertainty (Latin hypercube or scrambled Sobol, seeded).

    Parameters
    ----------
    plant : Plant
        Its ``uncertainty`` table gives the distributions.
    n : int
        Number of samples, positive.
    seed : int
        Seed of the sampler; the same seed gives the same samples.
    sampler : str
        ``"lhs"`` (Latin hypercube) or ``"sobol"`` (scrambled Sobol).

    Returns
    -------
    list of dict
        One dict per sample: parameter name to its value (array of the
        parameter's length).  A sample-free plant gives n empty dicts.
    """
    as_count(n, "n", minimum=1, expected="a positive number of samples")
    if sampler not in SAMPLERS:
        raise InputError(f"sampler must be one of {', '.join(SAMPLERS)}; got {sampler!r}")
    cols = _columns(plant)
    if not cols:
        return [{} for _ in range(n)]
    d = len(cols)
    engine = qmc.LatinHypercube(d=d, seed=seed) if sampler == "lhs" else qmc.Sobol(d=d, scramble=True, seed=seed)
    u = engine.random(n)
    u = np.clip(u, 1e-12, 1 - 1e-12)  # the normal's inverse CDF is infinite at 0 and 1
    values = np.empty((n, d))
    for k, (name, j) in enumerate(cols):
        spec = plant.uncertainty[name]
        if spec["distribution"] == "uniform":
            values[:, k] = spec["low"][j] + u[:, k] * (spec["high"][j] - spec["low"][j])
        else:
            values[:, k] = spec["mean"][j] + spec["std"][j] * stats.norm.ppf(u[:, k])
    out = []
    for i in range(n):
        sample: dict[str, np.ndarray] = {}
        for k, (name, j) in enumerate(cols):
            sample.setdefault(name, np.zeros(UNCERTAIN_PARAMETERS[name]))[j] = values[i, k]
        out.append(sample)
    return out


def check_uncertain(plant: Plant) -> None:
    """Refuse a plant with nothing to sample: no ``[uncertainty]`` table (every sample would be the nominal plant).

    Parameters
    ----------
    plant : Plant

    Raises
    ------
    InputError
        ``plant.uncertainty`` is empty; the message names the plant and the
        parameters a plant file's ``[uncertainty]`` table can give.
    """
    if not isinstance(plant, Plant):
        raise InputError(f"plant must be a Plant; got {type(plant).__name__}")
    if not plant.uncertainty:
        raise InputError(
            f"plant {plant.name!r} has no [uncertainty] table: nothing to sample (every sample would be the nominal plant); "
            f"give its plant file an [uncertainty] table of {', '.join(UNCERTAIN_PARAMETERS)}, or use alloc rms for the nominal plant"
        )


def _shift(position: np.ndarray, offset: np.ndarray) -> np.ndarray:
    return position - offset


def _quantiles(x: np.ndarray, q: tuple[float, ...]) -> np.ndarray:
    """Linear-interpolation quantiles that stay -inf (not NaN) where the lower neighbour is -inf (lost hover)."""
    with np.errstate(invalid="ignore"):
        linear = np.quantile(x, q)
    return np.where(np.isneginf(np.quantile(x, q, method="lower")), -np.inf, linear)


def perturbed_plant(plant: Plant, sample: dict[str, np.ndarray]) -> Plant:
    """The plant with one sample's parameters (a CG offset moves every position by its negative)."""
    changes: dict[str, object] = {}
    if "mass_kg" in sample:
        if sample["mass_kg"][0] <= 0:
            raise InputError(f"a sampled mass must be positive; got {sample['mass_kg'][0]}")
        changes["mass_kg"] = float(sample["mass_kg"][0])
    for name in ("inertia_scale", "thrust_coefficient"):
        if name in sample and not sample[name][0] > 0:
            raise InputError(f"a sampled {name} must be positive; got {sample[name][0]}")
    for name in ("torque_coefficient", "aero_scale"):
        if name in sample and sample[name][0] < 0:
            raise InputError(f"a sampled {name} must not be negative; got {sample[name][0]}")
    if "inertia_scale" in sample:
        changes["inertia_kg_m2"] = plant.inertia_kg_m2 * float(sample["inertia_scale"][0])
    if "thrust_coefficient" in sample:
        changes["thrust_coefficient"] = float(sample["thrust_coefficient"][0])
    if "torque_coefficient" in sample:
        changes["torque_coefficient"] = float(sample["torque_coefficient"][0])
    if "cg_offset_m" in sample:
        off = np.asarray(sample["cg_offset_m"], float)
        changes["rotors"] = tuple(replace(r, position_m=_shift(r.position_m, off)) for r in plant.rotors)
        if plant.aero is not None:
            a = plant.aero

            def move_s(s):
                return None if s is None else LiftingSurface(s.area_m2, s.span_m, s.chord_m, _shift(s.position_m, off))

            def move_b(b):
                return None if b is None else Body(b.length_m, b.diameter_m, _shift(b.position_m, off))
            changes["aero"] = Aero(a.area_m2, a.span_m, a.chord_m, move_s(a.wing), move_s(a.horizontal_tail), move_s(a.vertical_tail),
                                   move_b(a.fuselage), tuple(move_b(b) for b in a.booms))
    return replace(plant, **changes)


#: Half-width of every Wilson interval reported, in standard deviations (about 95 %; the figures' too).
WILSON_Z = 2.0


def wilson_interval(successes: object, n: object, *, z: float = WILSON_Z) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a binomial proportion: inside [0, 1], and of non-zero width at 0 or n successes.

    Parameters
    ----------
    successes : array_like
        Number of successes (may be fractional, as ``p̂ n``).
    n : array_like
        Number of trials (>= 1), broadcast with ``successes``.
    z : float
        Half-width in standard deviations (default :data:`WILSON_Z` = 2: about 95 %).

    Returns
    -------
    lower, upper : ndarray
        The interval's bounds, within [0, 1].
    """
    n = np.asarray(n, dtype=float)
    p = np.clip(np.asarray(successes, dtype=float) / n, 0.0, 1.0)
    denom = 1.0 + z**2 / n
    centre = (p + z**2 / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / denom
    return np.clip(centre - half, 0.0, 1.0), np.clip(centre + half, 0.0, 1.0)


def _proportion(outcomes: np.ndarray, decided: np.ndarray) -> dict[str, object]:
    """A Monte Carlo probability over the decided samples, with its Wilson interval and the undecided count."""
    n = int(np.count_nonzero(decided))
    k = int(np.count_nonzero(outcomes[decided] > 0.5))
    lo, hi = wilson_interval(k, n) if n else (np.nan, np.nan)
    return {"successes": k, "decided_samples": n, "undecided_samples": int(decided.size - n),
            "probability": k / n if n else None,
            "wilson_interval": None if not n else [float(lo), float(hi)], "wilson_z": WILSON_Z}


def _sample_margins(task: tuple) -> tuple[np.ndarray, float, float, int, tuple[float, float]]:
    """Margins of one sample along the requirement's directions, its exact disturbance and required scales, its
    failed trims and (``directional``) its certified interval on min m (NaN, NaN when not computed).

    A module-level function, so executors can ship it.  Hover outside the
    sample's AMS: every margin is -inf, both scales are 0, the interval -inf.
    """
    plant, sample, base_model, req, tilts, directional = task
    p = perturbed_plant(plant, sample)
    model: AeroModel = base_model
    if "cg_offset_m" in sample and p.aero is not None:
        model = MovedCentreAero(model, sample["cg_offset_m"], p.aero)
    if "aero_scale" in sample:
        model = ScaledAero(model, sample["aero_scale"][0])
    try:
        res = analyse(p, req, tilts=tilts, aero=model)
    except OriginOutsideError:  # hover outside the sample's AMS: every direction fails
        return np.full(_n_directions(req), -np.inf), 0.0, 0.0, 0, (-np.inf, -np.inf)
    bounds = (np.nan, np.nan)
    if directional and res.n_failed_trims == 0:
        cert = res.directional
        if cert is not None:
            bounds = (cert.lower, cert.upper)
    return res.margin, res.exact.disturbance_scale, res.exact.required_scale, res.n_failed_trims, bounds


def _n_directions(req: Requirements) -> int:
    from .rms import query_directions

    return int(query_directions(req).shape[0])


#: The metrics :meth:`UncertaintyResult.to_dict` summarises (exact ones first).
METRICS: tuple[str, ...] = ("controllable", "required_scale", "disturbance_scale", "mean_margin", "min_margin", "failure_percent",
                            "grid_controllable")


@dataclass(frozen=True, repr=False)
class UncertaintyResult(Result):
    """Margins of every sample along every query direction.

    Attributes
    ----------
    margins : ndarray, shape (n_samples, n_directions)
    directions : ndarray, shape (n_directions, k)
    samples : list of dict
    sampler : str
    seed : int
    disturbance_scales, required_scales : ndarray, shape (n_samples,)
        Each sample's exact containment scales of D and of D ⊕ M (0 when hover
        is lost).
    plant_name : str
    parameters : tuple of str
        The uncertain parameters sampled (the plant file's ``[uncertainty]`` keys).
    requirements : Requirements or None
    failed_trims : ndarray of int, shape (n_samples,) or None
        Each sample's trims that did not converge; a sample with any is
        undecided in every verdict (left out of the probabilities, counted).
    directional_bounds : ndarray, shape (n_samples, 2) or None
        Each sample's certified interval [lower, upper] on min m over every
        direction (NaN where not computed; None when the run did not certify).
    """

    _summary_fields = ("plant_name", "sampler", "n_samples", "seed")

    margins: np.ndarray
    directions: np.ndarray
    samples: list[dict[str, np.ndarray]]
    sampler: str
    seed: int
    disturbance_scales: np.ndarray | None = None
    required_scales: np.ndarray | None = None
    plant_name: str = ""
    parameters: tuple[str, ...] = ()
    requirements: Requirements | None = None
    failed_trims: np.ndarray | None = None
    directional_bounds: np.ndarray | None = None

    @property
    def n_samples(self) -> int:
        return int(self.margins.shape[0])

    @property
    def decided(self) -> np.ndarray:
        """Per sample, whether its verdicts rest on every trim (no failed trim), shape (n_samples,) bool."""
        if self.failed_trims is None:
            return np.ones(self.n_samples, dtype=bool)
        return np.asarray(self.failed_trims) == 0

    @property
    def probability(self) -> np.ndarray:
        """Per direction, the fraction of samples with m >= 0, shape (n_directions,)."""
        return np.mean(self.margins >= 0, axis=0)

    @property
    def probability_error(self) -> np.ndarray:
        """Monte Carlo standard error of :attr:`probability`: sqrt(p (1 - p) / N)."""
        p = self.probability
        return np.sqrt(p * (1 - p) / self.n_samples)

    def metric(self, name: str) -> np.ndarray:
        """One metric per sample.

        Parameters
        ----------
        name : str
            The grid's ``"mean_margin"``, ``"min_margin"``, ``"failure_percent"``,
            ``"grid_controllable"`` (eq. 31 on the grid, 0/1), or the exact
            ``"required_scale"``, ``"disturbance_scale"`` and ``"controllable"``
            (1.0 where ``required_scale >= 1``).

        Returns
        -------
        ndarray, shape (n_samples,)
            Margins [-], failure in %, scales [-], verdicts as 1.0 or 0.0.

        Raises
        ------
        InputError
            An unknown name.
        """
        stats = margin_stats_per_row(self.margins)
        stats["grid_controllable"] = stats.pop("controllable")
        stats["required_scale"] = self.required_scales
        stats["disturbance_scale"] = self.disturbance_scales
        stats["controllable"] = (self.required_scales >= 1.0).astype(float)
        if self.directional_bounds is not None:
            lo, hi = self.directional_bounds.T
            stats["directional_controllable"] = np.where(lo >= 0, 1.0, np.where(hi < 0, 0.0, np.nan))
        if name in stats:
            return stats[name]
        raise InputError(f"unknown metric {name!r}; expected one of: {', '.join(stats)}")

    def _science(self) -> dict[str, object]:
        """JSON-ready: mean, MC standard error and 5/50/95 % quantiles of each metric; the verdicts; the settings.

        ``controllable`` is P(required_scale >= 1), the exact verdict per
        sample; ``grid_controllable`` the paper's eq. 31 on the query grid.
        ``verdicts`` holds each verdict's probability over the decided
        samples with its Wilson interval (:func:`wilson_interval`), and the
        count of samples left undecided by a failed trim; the lowest
        per-direction probability has its Wilson interval too.
        """
        out: dict[str, object] = {"n_samples": self.n_samples, "sampler": self.sampler, "seed": self.seed}
        for name in METRICS:
            x = self.metric(name)
            finite = x[np.isfinite(x)]
            out[name] = {
                "mean": None if np.any(np.isnan(x)) else float(np.mean(x)),  # -inf is a value (a lost margin); NaN is missing
                "mc_standard_error": float(np.std(finite, ddof=1) / np.sqrt(finite.size)) if finite.size > 1 else float("nan"),
                "quantiles_5_50_95": [float(q) for q in _quantiles(x, (0.05, 0.5, 0.95))],
            }
        p = self.probability
        out["directions_with_probability_below_1"] = int(np.count_nonzero(p < 1))
        out["min_direction_probability"] = float(np.min(p))
        out |= {"plant": self.plant_name, "uncertain_parameters": list(self.parameters),
                "requirements": None if self.requirements is None else self.requirements.to_dict(),
                "n_directions": int(self.directions.shape[0])}
        out["failure_percent_measure"] = ("per sample, the percentage of the query directions with m < 0, the directions "
                                          "on the unit sphere of the scaled channels (a measure of that scaled sphere)")
        lo, hi = wilson_interval(np.min(p) * self.n_samples, self.n_samples)
        out["min_direction_probability_wilson_interval"] = [float(lo), float(hi)]
        decided = self.decided
        out["verdicts"] = {name: _proportion(self.metric(name), decided & np.isfinite(self.metric(name)))
                           for name in ("grid_controllable", "directional_controllable", "controllable")
                           if name != "directional_controllable" or self.directional_bounds is not None}
        if self.directional_bounds is None:
            out["verdicts"]["directional_controllable"] = None
            out["verdicts"]["directional_controllable_reason"] = "not computed (the run did not certify each sample)"
        out["verdicts"]["n_samples_with_failed_trims"] = int(decided.size - np.count_nonzero(decided))
        out["verdicts"]["definition"] = (
            "each verdict's probability over the samples where it is decided (a sample with a failed trim is undecided), "
            f"with its Wilson score interval (z = {WILSON_Z:g}, about 95 %)")
        return out

    def _arrays(self) -> dict[str, np.ndarray]:
        """The per-sample margins and scales, the sampled parameter values, the per-direction probabilities
        and their errors, and the directions (what :meth:`to_npz` writes).

        Returns
        -------
        dict of str to ndarray
            The arrays ``margins``
            (n_samples, n_directions), ``probability``, ``probability_error``,
            ``directions``, ``required_scales``, ``disturbance_scales``
            (n_samples,) and, for each uncertain parameter ``p``, its sampled
            values ``sample_<p>`` (n_samples, its length; the file's units), so
            a sensitivity study can relate each sample's scales to its values.
        """
        names = sorted(self.samples[0]) if self.samples else []
        values = {f"sample_{p}": np.array([np.atleast_1d(np.asarray(s[p], float)) for s in self.samples]) for p in names}
        return dict(margins=self.margins, probability=self.probability, probability_error=self.probability_error,
                    directions=self.directions, required_scales=self.required_scales,
                    disturbance_scales=self.disturbance_scales, **values)

    def convergence(self, name: str = "failure_percent") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Running mean of a metric over the first N samples and its standard error, for N = 1 .. n.

        Parameters
        ----------
        name : str
            A metric of :meth:`metric`.

        Returns
        -------
        n : ndarray, shape (n_samples,)
            N = 1 .. n_samples.
        mean : ndarray, shape (n_samples,)
            Mean of the metric over the first N samples.
        standard_error : ndarray, shape (n_samples,)
            Standard error of that mean (sample standard deviation / sqrt(N); 0 at N = 1).
        """
        x = self.metric(name)
        n = np.arange(1, x.size + 1)
        mean = np.cumsum(x) / n
        sq = np.cumsum(x**2) / n
        var = np.maximum(sq - mean**2, 0.0) * n / np.maximum(n - 1, 1)
        return n, mean, np.sqrt(var / n)

    def plot(self, *, title: str | None = None, fig: FigureBase | None = None) -> FigureBase:
        """The Monte Carlo convergence and per-direction probabilities (:func:`alloc.plots.draw_uncertainty`).

        Parameters
        ----------
        title : str, optional
        fig : matplotlib.figure.Figure or SubFigure, optional
            Where to draw (a new Figure when None).

        Returns
        -------
        matplotlib.figure.FigureBase
            The figure drawn on (``fig``, or a new Figure on matplotlib's
            object API: the user's pyplot backend is not touched).
        """
        from ..plots import draw_uncertainty

        return draw_uncertainty(self, title=title, fig=fig)


def check_samples_size(req: Requirements, n_samples: object) -> None:
    """Refuse a Monte Carlo run whose margins (samples x directions) would not fit in memory.

    Parameters
    ----------
    req : Requirements
        Gives the number of query directions.
    n_samples : int
        Samples asked for; anything but an integer is left to the sampler's check.
    """
    if isinstance(n_samples, (int, np.integer)) and not isinstance(n_samples, bool):
        from ..runtime.memory import require_memory

        require_memory(f"{n_samples:,} samples", n_samples, 8 * req.n_directions + 2_000, advice="ask for fewer samples")


def analyse_uncertainty(
    plant: Plant,
    req: Requirements | None = None,
    *,
    n_samples: int = 100,
    seed: int = 0,
    sampler: str = "lhs",
    tilts: object = None,
    map: MapLike | None = None,
    progress: Callable[[int], None] | None = None,
    directional: bool = False,
) -> UncertaintyResult:
    """Monte Carlo of the RMS/AMS comparison over the plant's parameter uncertainty.

    Parameters
    ----------
    plant : Plant
        Its ``uncertainty`` (the plant file's ``[uncertainty]`` table) gives
        the distributions; it must not be empty.
    req : Requirements, optional
        Default: the paper's, all four channels.
    n_samples : int
    seed : int
        Seed of the sampler; the same seed gives the same result with any ``map``.
    sampler : str
        ``"lhs"`` (Latin hypercube) or ``"sobol"`` (scrambled Sobol).
    tilts : array_like, shape (n_rotors,), optional
        Rotor tilts [rad] of every sample (default: the plant file's).
    map : callable, optional
        Map-like callable (``map(func, items)``, e.g. an executor's ``map``) for
        the samples; default serial in this process, with ``progress``.
    progress : callable, optional
        Called as ``progress(1)`` after each sample when ``map`` is None.
    directional : bool, optional
        Also certify each sample's directional verdict (1-10 s a sample in
        4-D, under 1 s in most 3-D cases; default False: not computed).

    Returns
    -------
    UncertaintyResult

    Raises
    ------
    InputError
        The plant has no ``[uncertainty]`` table (:func:`check_uncertain`):
        there is nothing to sample.
    """
    check_uncertain(plant)
    req = Requirements() if req is None else req
    check_samples_size(req, n_samples)
    samples = sample_parameters(plant, n_samples, seed=seed, sampler=sampler)
    from .rms import query_directions

    base = default_aero_model(plant)
    tasks = [(plant, s, base, req, tilts, directional) for s in samples]
    rows = run_map(_sample_margins, tasks, map, progress)
    margins = np.array([r[0] for r in rows])
    d_scales = np.array([r[1] for r in rows])
    r_scales = np.array([r[2] for r in rows])
    failed = np.array([r[3] for r in rows], dtype=int)
    bounds = np.array([r[4] for r in rows], dtype=float).reshape(-1, 2) if directional else None
    return UncertaintyResult(margins, query_directions(req), samples, sampler, seed, d_scales, r_scales, plant.name,
                             tuple(sorted(plant.uncertainty)), req, failed, bounds)
