"""``alloc optimize``: the rotor-tilt design study of Zhang et al. (2021)."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

import numpy as np

from ..design.requirement_set import (
    CONDITION_DEFINITIONS,
    COST_VERTICES,
    RMS_SOURCES,
)
from ._args import above_one, executor_args, output_args, plant_arg, requirements_arg, seed_int
from ._emit import Report, emit
from ._execution import stage, sweep_executor
from ._files import Figure, JsonFile, TextFile
from ._formatting import table_text
from ._plants import builtin_name, load_plant_arg, plant_label, plant_record, requirements_from_args, requirements_si, tilts_text
from ._units import REPORT_UNITS_NOTE, units_field

if TYPE_CHECKING:
    from ..design import DesignProblem, DesignStudy

__all__ = ["DESIGN_NAMES", "FIGURES", "add_parser", "design_files", "report_text", "run", "search_text"]

#: The figures ``alloc optimize`` writes (removed from the output folder when a run does not write them).
FIGURES: tuple[str, ...] = ("optimize_sweep.png", "optimize_sets.png", "optimize_cdf.png")
#: The designs a study can report; each is written as ``design_<name>.toml`` (an earlier run's others are removed).
DESIGN_NAMES: tuple[str, ...] = ("initial", "single", "multi")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc optimize`` and its options to the command's sub-parsers."""
    o = sub.add_parser(
        "optimize",
        help="rotor tilt angles that maximise the AMS's coverage of the RMS (cost J = Σ 1/λ)",
        description="Configuration optimization of the rotor tilts (Zhang et al. 2021): seeded differential evolution "
        "with a local polish under cond(S B) <= limit, and a dense sweep of the single angle.",
    )
    plant_arg(o, tilt_help="the initial design (the start, and the sign pattern of the searches)")
    requirements_arg(o, "the paper's")
    o.add_argument("--mode", choices=("single", "multi", "both"), default="both", help="parameterisation(s) to optimize (default both)")
    o.add_argument("--channels", nargs="+", default=["n_z", "p_dot", "r_dot"], metavar="C",
                   help="the design's channels (default n_z p_dot r_dot, the paper's eq. 13)")
    o.add_argument("--rms-source", choices=RMS_SOURCES, default="projection",
                   help="projection (default, the paper's): the design's coordinates of the vertices of the 4-D RMS "
                   "(12 x 12 x 24 = 3,456); three_channel: a new RMS in the design's channels (48 x 72 grid)")
    o.add_argument("--n-beta", nargs="+", type=int, metavar="N",
                   help="RMS direction grid (default 12 12 24 for the 4-D RMS of a projection, 48 72 for three_channel)")
    o.add_argument("--directions", choices=("grid", "uniform"), help="RMS directions: grid (default) or uniform")
    o.add_argument("--cost-vertices", choices=COST_VERTICES, default="query",
                   help="J sums 1/λ over every RMS vertex (query, default: eq. 3) or over the vertices of the RMS's convex hull")
    o.add_argument("--condition", choices=CONDITION_DEFINITIONS, default="scaled",
                   help="the constrained condition number: scaled cond(S B), S = 1/channel scales (default, units-free), "
                   "or force_moment: of the unscaled thrust [N] / moment [N m] matrix (the paper's probable reading)")
    o.add_argument("--condition-limit", type=above_one, default=None, metavar="C", help="limit of the condition number (default 10)")
    o.add_argument("--objective", choices=("cost", "required_scale"), default="cost",
                   help="minimise J = Σ 1/λ (default, the paper's) or maximise the exact required scale "
                   "(largest s with s·(disturbances ⊕ maneuvers) inside the AMS: the max-min counterpart of J)")
    o.add_argument("--failure-objective", choices=("worst", "mean"), help="add the worst or mean one-rotor-inoperative cost to J")
    o.add_argument("--failure-weight", type=float, default=1.0, metavar="W", help="weight of the failure term (default 1)")
    o.add_argument("--seed", type=seed_int, default=0, metavar="S", help="seed of the optimizers (default 0)")
    executor_args(o, default="serial", what="DE populations", note=": one evaluation takes about 0.25 ms, less than shipping it")
    output_args(o, "optimize-out", figures="the PNG figures")
    return o


def run(args: argparse.Namespace) -> int:
    """Run ``alloc optimize`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc optimize`` (as :func:`add_parser` declares them).

    Returns
    -------
    int
        0 on success, 1 when a requested optimization found no feasible design
        (the report is written and says why); bad input raises
        :class:`~alloc.errors.AllocError`, which :func:`alloc.cli.main` turns into status 2.
    """
    import time

    from .. import design
    from ..aircraft.channels import CHANNELS, check_channels
    from ..controllability.requirements import DEFAULT_N_BETA
    from ..design.point import verdicts_text
    from ..runtime.files import AtomicWriter

    plant, aero = load_plant_arg(args)
    channels = check_channels(args.channels)
    if args.rms_source == "projection":
        rms_channels = CHANNELS
        default_grid = DEFAULT_N_BETA[len(CHANNELS)]
    else:
        rms_channels = channels
        default_grid = design.DESIGN_N_BETA if len(channels) == 3 else DEFAULT_N_BETA.get(len(channels))
    n_beta = tuple(args.n_beta) if args.n_beta else default_grid
    req = requirements_from_args(argparse.Namespace(**(vars(args) | {"channels": list(rms_channels)})), n_beta=n_beta)
    limit = design.DEFAULT_CONDITION_LIMIT if args.condition_limit is None else args.condition_limit
    writer = AtomicWriter(args.out)

    t0 = time.perf_counter()
    with stage(f"RMS of {plant.name} ({args.rms_source})", 1, unit="RMS", quiet=args.quiet) as st:
        problem = design.DesignProblem(plant, req, condition_limit=limit, failure_objective=args.failure_objective,
                                       failure_weight=args.failure_weight, objective=args.objective, rms_source=args.rms_source,
                                       channels=channels, cost_vertices=args.cost_vertices, condition_definition=args.condition)
        st.update(1)
    rms_seconds = time.perf_counter() - t0
    with sweep_executor(args.executor, None, args.scheduler) as ex:
        pool = None if ex.kind == "serial" else (lambda fn, xs: ex.map(fn, list(xs)))
        study = design.design_study(problem, mode=args.mode, seed=args.seed, map=pool,
                                    stages=lambda desc, total, unit: stage(desc, total, unit=unit, quiet=args.quiet))
    seconds = {"rms": rms_seconds} | study.seconds
    data = study.to_dict() | {"plant": plant_record(plant, aero), "timings": seconds, "requirements": requirements_si(req),
                              "units": units_field(problem.channels, note=REPORT_UNITS_NOTE)}
    files = design_files(plant, study, args)

    def console() -> list[str]:
        return [f"plant {plant_label(plant)}, initial {tilts_text(plant)}; {aero.describe()}", report_text(study),
                *(f"verdicts of {name}: {verdicts_text(v)}" for name, v in study.verdicts.items()), search_text(study),
                "seconds: " + ", ".join(f"{k} {v:.4g}" for k, v in seconds.items())]

    report = Report(files=[*(TextFile(name, text) for name, text in files.items()), JsonFile("optimize.json", data),
                           *_figures(problem, study)],
                    lines=console, replaces=FIGURES + tuple(f"design_{name}.toml" for name in DESIGN_NAMES),
                    warnings=[f"alloc optimize: {name}: {reason}" for name, reason in study.infeasible.items()] if not study.feasible else (),
                    status=0 if study.feasible else 1)
    return emit(report, writer, quiet=args.quiet, figures=not args.no_figures)


def design_files(plant, study: DesignStudy, args: argparse.Namespace) -> dict[str, str]:
    """Each design of ``study`` as a plant file ``design_<name>.toml`` that every command reads (``--plant FILE``).

    ``plant`` is the study's plant (its file is the template); ``args`` the command's options (named in the comment).

    The plant's own file with the design's tilts and the name ``<plant>_<design>``; a comment says where it came
    from.  A plant made in code has no file to start from: then none is written.
    """
    from ..aircraft.plant import plant_file_text

    if not plant.source:
        return {}
    origin = builtin_name(plant) or plant.source
    out = {}
    for name, tilts in study.designs.items():
        pt = study.points[name]
        comment = (f"{plant.name}_{name}: design {name!r} of alloc optimize (mode {args.mode}, seed {args.seed}; {' '.join(sys.argv[1:])})\n"
                   f"from {origin} (sha256 {plant.source_sha256}); only name and the rotors' tilt_deg differ from that file\n"
                   f"J = {pt.cost!r}, required scale {pt.required_scale!r}, cond(S B) {pt.condition_number_scaled!r}")
        out[f"design_{name}.toml"] = plant_file_text(plant, tilts, name=f"{plant.name}_{name}", comment=comment)
    return out


def _figures(problem: DesignProblem, study: DesignStudy) -> list[Figure]:
    """The sweep (fig. 11), the sections (figs. 12, 14, 15) and the margin-factor CDF (fig. 13)."""
    from .. import plots
    from ..design import INFEASIBLE_COST, describe_objective, design_sections
    from ..design.point import verdicts_text

    plant, designs, points = problem.plant, study.designs, study.points
    by_scale = problem.objective == "required_scale"
    # The sweep holds the objective; so do the marks (J + the failure term when one is chosen).
    marks = {"initial": (float(np.degrees(abs(designs["initial"][0]))), points["initial"].objective_value)}
    if "single" in designs:
        marks["optimum"] = (float(np.degrees(abs(designs["single"][0]))), points["single"].objective_value)
    marks = {k: (a, (-v if by_scale else (np.nan if v >= INFEASIBLE_COST else v))) for k, (a, v) in marks.items()}
    values = -study.sweep_cost if by_scale else np.where(study.sweep_cost >= INFEASIBLE_COST, np.nan, study.sweep_cost)
    cond_label = "cond(S B)" if problem.condition_definition == "scaled" else "cond(B thrust/moment)"
    label = describe_objective(problem).objective
    src = "projection of the 4-D RMS" if problem.rms_source == "projection" else "3-channel RMS"
    verdict_lines = "".join(f"\n{name}: {verdicts_text(v)}" for name, v in study.verdicts.items())

    def sweep(path) -> None:
        plots.plot_design_sweep(study.sweep_deg, values, study.sweep_condition, problem.condition_limit, marks, path,
                                title=f"{plant_label(plant)}: objective and constraint against the single tilt angle",
                                **({"value_label": "required scale s (exact, maximised)", "value_symbol": "s", "log": False}
                                   if by_scale else {"value_label": label}), condition_label=cond_label)

    def sections(path) -> None:
        plots.plot_design_sections(design_sections(problem, designs), path,
                                   title=f"{plant_label(plant)}: RMS ({src}) and the AMS of each design ({', '.join(problem.channels)})"
                                   + verdict_lines)

    def cdf(path) -> None:
        plots.plot_margin_cdf({name: problem.margin_factors(t) for name, t in designs.items()}, path,
                              title=f"{plant_label(plant)}: margin factors of all {problem.directions.shape[0]:,} RMS vertices"
                              + verdict_lines)

    return [Figure("optimize_sweep.png", sweep), Figure("optimize_sets.png", sections), Figure("optimize_cdf.png", cdf)]


def search_text(study: DesignStudy) -> str:
    """One line on each differential evolution of ``study``: converged, or stopped at its generation cap (then its optimum is a
    budget's best, and its last digits can change with the platform's rounding)."""
    parts = []
    for name, info in study.searches.items():
        state = (f"converged after {info['generations']} of {info['max_generations']} generations" if info["converged"] else
                 f"stopped at its cap of {info['max_generations']} generations (not converged)")
        parts.append(f"{name} {state}, {info['evaluations']:,} evaluations" + ("; its start kept" if info["start_kept"] else ""))
    return "searches (differential evolution): " + ("; ".join(parts) if parts else "none")


def report_text(study: DesignStudy) -> str:
    """The printed report: the paper's table 1 columns with J in three forms, both condition numbers, the
    exact scales, the grid metrics over all and over distinct vertices, and the paper's values beside them.

    Parameters
    ----------
    study : DesignStudy
        A finished study (:func:`alloc.design.design_study`).

    Returns
    -------
    str
        Lines of text, no trailing newline.
    """
    from ..controllability.paper import PAPER_DESIGN_TABLE
    from ..design import INFEASIBLE_COST, describe_objective

    problem, points = study.problem, study.points
    ds = problem.design_set
    n, n_hull, n_unique = ds.n_vertices, ds.hull_index.size, ds.unique_index.size

    def num(v: float, fmt: str) -> str:
        return "-" if v is None or not np.isfinite(v) or v >= INFEASIBLE_COST else format(v, fmt)

    rows, unique_rows = [], []
    for name in ("initial", "single", "multi"):
        if name not in points:
            if name in study.infeasible:
                rows.append([name, "none feasible"] + ["-"] * 11)
            continue
        pt = points[name]
        paper = PAPER_DESIGN_TABLE.get(name)
        rows.append([name, " ".join(f"{a:+.1f}" for a in pt.angles_deg), num(pt.cost, ".2f"), num(pt.cost_mean, ".4f"),
                     num(pt.cost_hull, ".2f"), num(pt.oei_worst_cost, ".2f"), f"{pt.condition_number_scaled:.2f}",
                     f"{pt.condition_number_force_moment:.2f}", f"{pt.required_scale:.3f}", f"{pt.disturbance_scale:.3f}",
                     f"{pt.min_margin:.3f}", f"{pt.mean_margin:.3f}", "-" if paper is None else f"J {paper[0]} / cond {paper[1]}"])
        unique_rows.append([name, num(pt.unique["cost"], ".2f"), f"{pt.unique['min_margin']:.3f}", f"{pt.unique['mean_margin']:.3f}",
                            f"{pt.unique['failure_percent']:.2f} %", f"{pt.failure_percent:.2f} %"])
    src = ("projection of the 4-D RMS (" + ", ".join(ds.rms.channels) + ")") if ds.source == "projection" else "3-channel RMS"
    lines = [
        (f"plant {problem.plant.name}, design channels {', '.join(problem.channels)}, RMS: {src}, {n:,} vertices "
         f"({n_unique:,} distinct, {n_hull} on its hull), seed {study.seed}"),
        f"objective: {describe_objective(problem)}",
        table_text(rows, ["design", "angles [deg]", f"J ({n:,})", "mean 1/λ", f"J hull ({n_hull})", "J OEI worst", "cond S·B",
                          "cond F/M", "required scale", "disturbance scale", "min(m)", "mean(m)", "paper (its vehicle)"]),
        f"over the {n_unique:,} distinct vertices (the grid repeats its poles):",
        table_text(unique_rows, ["design", f"J ({n_unique:,})", "min(m)", "mean(m)", "failure", f"failure ({n:,})"]),
        ("J: Σ 1/λ, λ = a_AMS/a_RMS (eq. 2-3); J hull: over the vertices of the RMS's convex hull (the reading comparable "
         "with the paper's J); cond S·B: rows over the channel scales; cond F/M: thrust [N] / moments [N m] (the paper's "
         "probable reading); required / disturbance scale: exact containment of D ⊕ M / D in the design's AMS (controllable "
         "when >= 1); m: eq. 32 on the RMS vertices (sampled)"),
    ]
    return "\n".join(lines)
