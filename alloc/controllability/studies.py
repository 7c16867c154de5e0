"""The RMS paper's resolution studies (tables 1 and 2): the same analysis at growing direction or attitude resolution."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .._result import Result
from ..aircraft.plant import Plant
from ..errors import InputError
from ..runtime.executor import MapLike, run_map
from .disturbance import DisturbanceSet, disturbance_points
from .requirements import Requirements
from .rms import RMSResult, analyse
from .verdicts import Verdict

__all__ = ["STUDY_KINDS", "ResolutionStudy", "attitude_study", "direction_study", "resolution_study", "study_levels"]


def _study_level(task: tuple[Plant, Requirements, DisturbanceSet | None]) -> RMSResult:
    """One row of a study (module level, so executors can ship it to workers)."""
    plant, req, dist = task
    return analyse(plant, req, disturbance=dist)


def _run_levels(tasks: list, map: MapLike | None, progress: Callable[[int], None] | None) -> list[RMSResult]:
    return run_map(_study_level, tasks, map, progress)


def direction_study(
    plant: Plant,
    req: Requirements,
    counts: Sequence[Sequence[int]] = ((6, 6, 12), (12, 12, 24), (24, 24, 48), (48, 48, 96)),
    *,
    map: MapLike | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[tuple[tuple[int, ...], RMSResult]]:
    """Table 1: the same disturbance set, query grids of growing resolution (rows through ``map``, a map-like callable; default serial).

    Parameters
    ----------
    plant : Plant
        The aircraft.
    req : Requirements
        The base requirements; each row changes only the grid directions (``directions="grid"``, ``n_beta``).
    counts : sequence of sequence of int
        The angle counts ``n_beta`` of each row (k - 1 numbers each).
    map : callable, optional
        Map-like callable (``map(func, items)``) that runs the rows; default
        serial in this process.
    progress : callable, optional
        Called as ``progress(1)`` after each row when ``map`` is None.

    Returns
    -------
    list of (tuple of int, RMSResult)
        Each resolution from ``counts`` with its analysis, in the order given.
    """
    dist = disturbance_points(plant, req)
    tasks = [(plant, req.with_(directions="grid", n_beta=tuple(c)), dist) for c in counts]
    return [(tuple(c), r) for c, r in zip(counts, _run_levels(tasks, map, progress))]


def attitude_study(
    plant: Plant,
    req: Requirements,
    counts: Sequence[int] = (2, 5, 10, 20, 40, 80),
    *,
    map: MapLike | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[tuple[int, RMSResult]]:
    """Table 2: the same query directions, attitude grids n_Φ = n_Θ of growing resolution (rows through ``map``, a map-like callable; default serial).

    Parameters
    ----------
    plant : Plant
        The aircraft.
    req : Requirements
        The base requirements; each row changes only the attitude grid (``n_phi = n_theta``).
    counts : sequence of int
        n_Φ = n_Θ of each row.
    map : callable, optional
        Map-like callable (``map(func, items)``) that runs the rows; default
        serial in this process.
    progress : callable, optional
        Called as ``progress(1)`` after each row when ``map`` is None.

    Returns
    -------
    list of (int, RMSResult)
        Each resolution from ``counts`` with its analysis, in the order given.
    """
    tasks = [(plant, req.with_(n_phi=int(n), n_theta=int(n)), None) for n in counts]
    return [(int(n), r) for n, r in zip(counts, _run_levels(tasks, map, progress))]


#: The study kinds :func:`resolution_study` runs.
STUDY_KINDS: tuple[str, ...] = ("directions", "attitude")


def study_levels(req: Requirements, kind: str) -> list:
    """The resolutions of a study: the paper's four grids (4-D; 1/2, 1, 2, 4 × the requirement's in 3-D) or n_Φ = n_Θ.

    Parameters
    ----------
    req : Requirements
        The base requirements (their channels and grid counts ``beta_counts`` set the direction levels).
    kind : str
        One of :data:`STUDY_KINDS`: ``"directions"`` (table 1) or ``"attitude"`` (table 2).

    Returns
    -------
    list
        ``"directions"``: tuples of the k - 1 angle counts of each grid; ``"attitude"``: the ints n_Φ = n_Θ
        (2, 5, 10, 20, 40, 80).

    Raises
    ------
    InputError
        For another ``kind``, naming the known ones.
    """
    if kind == "attitude":
        return [2, 5, 10, 20, 40, 80]
    if kind != "directions":
        raise InputError(f"study must be one of {', '.join(STUDY_KINDS)}; got {kind!r}")
    if len(req.channels) == 4:
        return [(6, 6, 12), (12, 12, 24), (24, 24, 48), (48, 48, 96)]
    c = req.beta_counts
    return [tuple(max(1, n // 2) for n in c), c, tuple(2 * n for n in c), tuple(4 * n for n in c)]


@dataclass(frozen=True, repr=False)
class ResolutionStudy(Result):
    """One of the paper's resolution studies (tables 1 and 2): the same analysis at growing resolution.

    Attributes
    ----------
    kind : str
        ``"directions"`` or ``"attitude"``.
    rows : list of (str, RMSResult)
        Each resolution's label (``"12 x 12 x 24"``, ``"10 x 10"``) and result.
    requirements : Requirements
    plant_name : str
    """

    _summary_fields = ("kind", "plant_name", "resolutions")

    kind: str
    rows: list[tuple[str, RMSResult]]
    requirements: Requirements
    plant_name: str

    def directional_verdicts(self) -> list[Verdict]:
        """Each row's certified directional verdict (:attr:`RMSResult.directional_verdict`).

        The directions study changes only the query grid, which the
        certificate does not use: its rows share the first row's certificate
        (one computation).  The attitude study certifies every row.
        """
        if self.kind == "directions" and self.rows:
            first = self.rows[0][1].directional_verdict
            return [first] * len(self.rows)
        return [res.directional_verdict for _, res in self.rows]

    @property
    def resolutions(self) -> tuple[str, ...]:
        """The label of each row (``"12 x 12 x 24"``, ``"10 x 10"``)."""
        return tuple(label for label, _ in self.rows)

    @property
    def timings(self) -> dict[str, object]:
        """Each row's wall times [s] by stage, under ``"rows"`` in row order."""
        return {"rows": [dict(res.seconds) for _, res in self.rows]}

    def to_dict(self, *, timings: bool = True) -> dict[str, object]:
        """JSON-ready (see :meth:`Result.to_dict`); the rows' wall times under ``"timings"``."""
        out = super().to_dict(timings=False)
        if timings:
            out["timings"] = self.timings
        return out

    def _science(self) -> dict[str, object]:
        """The settings and each row's three verdicts and grid metrics."""
        directional = self.directional_verdicts()
        return {"plant": self.plant_name, "study": self.kind, "requirements": self.requirements.to_dict(), "rows": [
            {"resolution": label, "n_directions": res.n_directions, "mean_margin": res.mean_margin, "min_margin": res.min_margin,
             "failure_percent": res.failure_percent, "grid_controllable": res.grid_controllable,
             "searched_worst_margin": res.worst_direction.margin, "required_scale": res.exact.required_scale,
             "disturbance_scale": res.exact.disturbance_scale, "controllable": res.controllable,
             "directional_controllable": d.value,
             "directional_min_margin": None if d.numbers["lower"] is None else [d.numbers["lower"], d.numbers["upper"]],
             "verdict_reason": next((v.reason for v in (res.grid_verdict, d, res.containment_verdict) if v.reason), None)}
            for (label, res), d in zip(self.rows, directional)],
            "notes": {"min_margin": "the grid's minimum of eq. 32 (sampled)",
                      "searched_worst_margin": "eq. 32 minimised over all directions by a search (grid-free)",
                      "controllable": "exact: required_scale >= 1 (every disturbance with every maneuver inside the AMS)",
                      "directional_controllable": "eq. 31 along every direction: the certified interval [lower, upper] on "
                                                  "min m (directional_min_margin); null (undecided) with verdict_reason"}}

    def csv_rows(self) -> list[list[object]]:
        """A header and one row per resolution (floats as ``repr``, so they read back exactly)."""
        out: list[list[object]] = [["resolution", "n_directions", "mean_margin", "min_margin", "failure_percent",
                                    "searched_worst_margin", "required_scale", "seconds"]]
        for label, res in self.rows:
            out.append([label, res.n_directions, repr(res.mean_margin), repr(res.min_margin), repr(res.failure_percent),
                        repr(res.worst_direction.margin), repr(res.exact.required_scale), repr(sum(res.seconds.values()))])
        return out


def resolution_study(
    plant: Plant, req: Requirements, kind: str, *, map: MapLike | None = None, progress: Callable[[int], None] | None = None
) -> ResolutionStudy:
    """Table 1 (``kind="directions"``) or table 2 (``"attitude"``) of the RMS paper at :func:`study_levels`.

    Parameters
    ----------
    plant : Plant
        The aircraft.
    req : Requirements
        The base requirements; each row changes only the resolution of ``kind``.
    kind : str
        ``"directions"`` (query grids, one disturbance set for all rows) or ``"attitude"`` (n_Φ = n_Θ).
    map : callable, optional
        Map-like callable (``map(func, items)``) that runs the rows; default serial in this process.
    progress : callable, optional
        Called as ``progress(1)`` after each row when ``map`` is None.

    Returns
    -------
    ResolutionStudy
        The rows labelled ``"12 x 12 x 24"`` (directions) or ``"10 x 10"`` (attitude), in level order.

    Raises
    ------
    InputError
        For an unknown ``kind``.
    """
    levels = study_levels(req, kind)
    if kind == "directions":
        rows = [(" x ".join(str(n) for n in c), r) for c, r in direction_study(plant, req, levels, map=map, progress=progress)]
    else:
        rows = [(f"{n} x {n}", r) for n, r in attitude_study(plant, req, levels, map=map, progress=progress)]
    return ResolutionStudy(kind, rows, req, plant.name)
