"""``alloc rms``: the required moment set against the hover AMS, and the paper's resolution studies."""

from __future__ import annotations

import argparse
import dataclasses
from functools import partial

from ._args import executor_args, output_args, plant_arg, requirements_arg
from ._emit import Report, emit
from ._execution import stage, sweep_executor
from ._files import ArraysFile, CsvFile, Figure, JsonFile, TextFile
from ._formatting import metrics_row, table_text
from ._plants import load_plant_arg, plant_label, plant_record, requirements_from_args, requirements_si, tilts_text
from ._units import REPORT_UNITS_NOTE, units_field

__all__ = ["FIGURES", "add_parser", "run"]

#: The figures ``alloc rms`` writes (a run that does not write one removes the earlier run's copy).
FIGURES: tuple[str, ...] = ("rms_sets.png",)


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc rms`` and its options to the command's sub-parsers."""
    r = sub.add_parser(
        "rms",
        help="required moment set of a plant against its hover AMS: margins and resolution studies",
        description="Required moment set (trim, attitude deviations, disturbance hull, maneuver cuboid) against the "
        "rotors' AMS from hover, three verdicts: controllable (every disturbance with every maneuver inside the AMS, "
        "exact for the disturbance points, by support functions), directional_controllable (eq. 31 along every direction, "
        "certified interval on the least margin), grid_controllable (the paper's eq. 31 on its query grid, sampled); "
        "and the searched worst direction and the paper's margins m = (a_AMS - a_RMS)/a_AMS on its query grid.",
    )
    plant_arg(r)
    requirements_arg(r, "the paper's, data/requirements/paper.toml")
    r.add_argument("--channels", nargs="+", metavar="C", help="channels (default: the requirements', all four)")
    r.add_argument("--n-beta", nargs="+", type=int, metavar="N", help="direction angle counts, k-1 numbers (default 12 12 24 in 4-D, 12 24 in 3-D)")
    r.add_argument("--n-attitude", nargs=2, type=int, metavar=("N_PHI", "N_THETA"), help="attitude grid (default 10 10)")
    r.add_argument("--directions", choices=("grid", "uniform"), help="n-spherical grid (paper) or uniform on the scaled sphere")
    r.add_argument("--n-uniform", type=int, metavar="N", help="number of uniform directions (default 3456)")
    r.add_argument("--refine", action="store_true",
                   help="also refine the envelope and attitude samples around the binding cases until both containment "
                   "scales change by < 1e-6 (each step reported; the scales stay upper bounds for the continuous envelope)")
    r.add_argument("--no-directional", action="store_true",
                   help="skip the certified directional verdict (1-10 s in 4-D, up to tens of seconds for some sets): it "
                   "is then printed and written as undecided, not computed")
    r.add_argument("--study", choices=("directions", "attitude"), help="run the paper's resolution study instead of one analysis")
    executor_args(r, default="serial", what="study rows",
                  note=": the largest row takes most of the time, so a pool saves little and its workers run one BLAS "
                  "thread each; measured here, the directions study 4.3 s serially against 5.2 s on a 2-worker pool")
    output_args(r, "rms-out")
    return r


def run(args: argparse.Namespace) -> int:
    """Run ``alloc rms`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc rms`` (as :func:`add_parser` declares them).

    Returns
    -------
    int
        0 on success; bad input raises :class:`~alloc.errors.AllocError`, which
        :func:`alloc.cli.main` turns into status 2.
    """
    from ..controllability import analyse, plane_sections
    from ..errors import InputError
    from ..runtime.files import AtomicWriter

    if args.study is None and args.scheduler is not None:
        raise InputError("--scheduler applies to --study (its rows run on the executor); without --study alloc rms runs one "
                         "analysis here: drop --scheduler, or add --study directions|attitude")
    plant, aero = load_plant_arg(args)
    req = requirements_from_args(args)
    writer = AtomicWriter(args.out)
    if args.study is not None:
        return emit(_study_report(args, plant, aero, req), writer, quiet=args.quiet, figures=not args.no_figures)

    res = analyse(plant, req)
    if args.no_directional:
        res = dataclasses.replace(res, skip_directional=True)
    refined = None
    if args.refine:
        from ..controllability.refinement import refine_disturbance

        refined = refine_disturbance(plant, req, ams=res.ams)
    extra = {} if refined is None else {"refinement": refined.to_dict()}
    data = res.to_dict() | extra | {"plant": plant_record(plant, aero), "requirements": requirements_si(res.requirements),
                                    "units": units_field(res.channels, note=REPORT_UNITS_NOTE)}

    def sets_figure(path) -> None:
        from .. import plots

        plots.plot_rms_cross_sections(
            plane_sections(res),
            path,
            title=f"{plant_label(plant)}: RMS (disturbance + maneuver) and AMS in the channel-pair planes\n"
            f"{verdict_text(res)}",
            channels=res.channels,
            binding_point=binding_point(res),
            worst_point=res.worst_direction.a_required * res.worst_direction.direction,
        )

    report = Report(files=[JsonFile("rms.json", data), ArraysFile("rms.npz", res.to_npz), Figure("rms_sets.png", sets_figure)],
                    lines=lambda: _analysis_lines(plant, aero, req, res, refined), replaces=FIGURES)
    return emit(report, writer, quiet=args.quiet, figures=not args.no_figures)


#: The grid-metric columns of the printed tables.
_HEADER = ["resolution", "directions", "mean(m) grid", "min(m) grid", "failure grid"]


def _study_report(args: argparse.Namespace, plant, aero, req) -> Report:
    """The resolution study of ``--study``: its table (Markdown and console), CSV and JSON."""
    from ..controllability import resolution_study, study_levels
    from ..controllability.paper import PAPER_TABLE_ATTITUDE, PAPER_TABLE_DIRECTIONS
    from ..controllability.verdicts import verdict_word

    levels = study_levels(req, args.study)
    with sweep_executor(args.executor, None, args.scheduler) as ex, \
            stage(f"{args.study} study rows", len(levels), unit="row", quiet=args.quiet) as rows_done:
        study = resolution_study(plant, req, args.study, map=partial(ex.map, progress=rows_done.update))
    table = PAPER_TABLE_DIRECTIONS if args.study == "directions" else PAPER_TABLE_ATTITUDE
    paper = {(" x ".join(map(str, c)) if args.study == "directions" else f"{c} x {c}"): (mean, mn, fail) for c, mean, mn, fail in table}
    rows = []
    for (label, res), d in zip(study.rows, study.directional_verdicts()):
        ref = paper.get(label) if len(req.channels) == 4 else None
        paper_text = "-" if ref is None else f"{ref[0]:.3f} / {ref[1]:.3f} / {ref[2]:.2f} %"
        cert = d.word if d.numbers["lower"] is None else f"{d.word} [{d.numbers['lower']:.4f}, {d.numbers['upper']:.4f}]"
        rows.append(metrics_row(label, res) + [f"{res.worst_direction.margin:.3f}", f"{res.exact.required_scale:.3f}", paper_text,
                                               verdict_word(res.grid_controllable), cert, verdict_word(res.controllable)])
    full_header = _HEADER + ["searched worst m", "required scale (exact)", "paper (its vehicle): mean / min / failure",
                             "grid_controllable", "directional_controllable: min m (certified)", "controllable"]
    md = "| " + " | ".join(full_header) + " |\n|" + "---|" * len(full_header) + "\n"
    md += "".join("| " + " | ".join(r) + " |\n" for r in rows)
    data = study.to_dict() | {"plant": plant_record(plant, aero), "requirements": requirements_si(study.requirements),
                              "units": units_field(req.channels, note=REPORT_UNITS_NOTE)}
    lines = [f"plant {plant_label(plant)}, {args.study} study, {tilts_text(plant)}, channels {', '.join(req.channels)}",
             aero.describe(), table_text(rows, full_header)]
    return Report(files=[TextFile(f"rms_study_{args.study}.md", md), CsvFile(f"rms_study_{args.study}.csv", study.csv_rows()),
                         JsonFile(f"rms_study_{args.study}.json", data)], lines=lines)


def _analysis_lines(plant, aero, req, res, refined) -> list[str]:
    """The printed summary of one analysis: the set-up, the grid metrics, the verdicts, the refinement, the time."""
    lines = [f"plant {plant_label(plant)}, {tilts_text(plant)}, channels {', '.join(res.channels)}, {res.n_directions:,} "
             f"{res.direction_kind} directions, {res.disturbance.points.shape[0]:,} disturbance points, "
             f"{len(res.failed_trims())} failed trims",
             aero.describe(),
             table_text([metrics_row(" x ".join(map(str, req.beta_counts)) if res.direction_kind == "grid" else "uniform", res)], _HEADER)]
    lines += verdict_lines(res)
    if refined is not None:
        first = refined.steps[0]
        lines.append(f"refined samples (around the binding cases; sampled, upper bounds for the continuous envelope): "
                     f"required_scale {first.required_scale:.6f} -> {refined.required_scale:.6f}, disturbance_scale "
                     f"{first.disturbance_scale:.6f} -> {refined.disturbance_scale:.6f} in {len(refined.steps) - 1} steps, "
                     f"{refined.points.shape[0]:,} points, {refined.stop_reason}"
                     + (f"; {refined.n_failed_trims} trims failed" if refined.n_failed_trims else ""))
        lines += [f"  step {i}: {step.n_points:,} points, required_scale {step.required_scale:.9f}, "
                  f"disturbance_scale {step.disturbance_scale:.9f}" for i, step in enumerate(refined.steps)]
    lines.append(f"{sum(res.seconds.values()):.3f} s (analysis; the exact check and the search are timed in bench/)")
    return lines


def verdict_text(res) -> str:
    """The three verdicts for a figure title, one line each with its number."""
    con, dirv, grid = res.containment_verdict, res.directional_verdict, res.grid_verdict
    lines = [f"controllable (D ⊕ M in the AMS, exact for the points): {con.word}, required scale "
             f"{res.exact.required_scale:.3f}{_undecided_tail(con, short=True)}"]
    if dirv.numbers["lower"] is None:
        lines.append(f"directional_controllable (every direction, certified): {dirv.word}{_undecided_tail(dirv, short=True)}")
    else:
        lines.append(f"directional_controllable (every direction, certified): {dirv.word}, min m in "
                     f"[{dirv.numbers['lower']:.4f}, {dirv.numbers['upper']:.4f}]{_undecided_tail(dirv, short=True)}")
    lines.append(f"grid_controllable (eq. 31, {res.n_directions:,} directions, sampled): {grid.word}, "
                 f"min(m) {res.min_margin:.3f}, failure {res.failure_percent:.2f} %{_undecided_tail(grid, short=True)}")
    return "\n".join(lines)


def _undecided_tail(verdict, *, short: bool = False) -> str:
    """`` (why undecided)`` for an undecided verdict, else ``""``; ``short``: the failed-trim count only."""
    if verdict.value is not None:
        return ""
    n = verdict.numbers
    if short and n.get("n_failed_trims"):
        return f" ({n['n_failed_trims']:,} of {n['n_trims']:,} trims failed)"
    return f" ({verdict.reason})"


def binding_point(res):
    """``point + maneuver corner`` of the required scale's binding case, or None (SI, relative to hover)."""
    b = res.exact.required_binding
    if b is None:
        return None
    return b.point + (0.0 if b.maneuver_corner is None else b.maneuver_corner)


def verdict_lines(res) -> list[str]:
    """The three verdicts, labelled, each with its numbers: containment (with its binding case), the searched worst
    direction, the certified directional verdict, the paper's grid verdict.  An undecided verdict says why (the
    failed trims)."""
    import math

    ex, wd = res.exact, res.worst_direction
    con, dirv, grid = res.containment_verdict, res.directional_verdict, res.grid_verdict
    lines = [(f"controllable (exact, every disturbance with every maneuver): {con.word}{_undecided_tail(con)}; "
              f"required_scale {ex.required_scale:.4f}, disturbance_scale {ex.disturbance_scale:.4f}, "
              f"{ex.disturbance_points_outside:,} of {ex.n_points:,} disturbance points outside the AMS")]
    b = ex.required_binding
    if b is not None:
        src = res.disturbance.describe(b.point_index)
        where = "hover" if src.get("kind") == "hover" else (
            f"{src['kind']} point at v_C = ({', '.join(f'{v:g}' for v in src['v_control_m_s'])}) m/s, "
            f"phi {src['phi_deg']:.1f} deg, theta {src['theta_deg']:.1f} deg")
        corner = "" if b.maneuver_corner is None else " + maneuver corner (" + ", ".join(
            f"{c} {v:+.3g}" for c, v in zip(res.channels, b.maneuver_corner)) + ")"
        twins = "" if not b.tied_facets else " (tied with facet " + ", ".join(str(j) for j in b.tied_facets) + ")"
        lines.append(f"  binding case: facet {b.facet}{twins}, disturbance point {b.point_index} ({where}){corner}")
    d = ", ".join(f"{c} {v:+.4f}" for c, v in zip(res.channels, wd.direction))
    m = wd.margin if math.isfinite(wd.margin) else float("-inf")
    twins = "" if not len(wd.tied_directions) else f"; tied with {len(wd.tied_directions)} other direction(s) (rms.json: worst_direction.tied_directions)"
    lines.append(f"worst direction (searched, grid-free): m = {m:.4f} along ({d}); "
                 f"a_D {wd.a_disturbance:.4g}, a_M {wd.a_maneuver:.4g}, a_AMS {wd.a_attainable:.4g}{twins}")
    cert = res.directional
    if cert is None:
        lines.append(f"directional_controllable (eq. 31 over every direction, certified): {dirv.word}{_undecided_tail(dirv)}")
    else:
        w = ", ".join(f"{c} {v:+.4f}" for c, v in zip(res.channels, cert.witness))
        lines.append(f"directional_controllable (eq. 31 over every direction, certified): {dirv.word}{_undecided_tail(dirv)}; "
                     f"min m in [{cert.lower:.12f}, {cert.upper:.12f}], gap {cert.gap:.2g}, witness ({w}), {cert.status}")
    lines.append(f"grid_controllable (eq. 31 on {res.n_directions:,} {res.direction_kind} directions, sampled): "
                 f"{grid.word}{_undecided_tail(grid)}; min(m) {res.min_margin:.4f}, mean(m) {res.mean_margin:.4f}, "
                 f"failure {res.failure_percent:.2f} % (share of the scaled-sphere directions)")
    return lines
