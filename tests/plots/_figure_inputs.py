"""Small inputs for every figure of :mod:`alloc.plots`, and a call of every draw and plot function on them.

Used in-process by the figure tests and, in a subprocess, by the backend
test (so it imports nothing from pytest or the test suite's conftest).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path

import numpy as np


def _ring(n: int = 36) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([np.cos(t), np.sin(t)])


def verify_arrays() -> dict[str, object]:
    rng = np.random.default_rng(0)
    ref = rng.uniform(1.0, 5.0, 40)
    err = {"hrep": np.where(np.arange(40) < 10, 0.0, 1e-15), "scipy": np.full(40, 1e-10)}
    return {"reference_name": "lp:highs", "reference": ref, "scales": {k: ref * (1 + e) for k, e in err.items()},
            "errors": err, "tolerances": {"hrep": 1e-9, "scipy": 1e-6},
            "times": {"lp:highs": 10.0 ** rng.uniform(-4, -3, 30), "hrep": 10.0 ** rng.uniform(-6, -5, 30)}}


def rms_sections() -> list[dict[str, object]]:
    d = _ring()
    return [{"pair": pair, "directions": d, "a_disturbance": np.full(36, 0.2), "a_maneuver": np.full(36, 0.3),
             "a_attainable": 1.0 + 0.4 * d[:, 0] ** 2} for pair in (("n_z", "p_dot"), ("p_dot", "r_dot"))]


def design_inputs() -> dict[str, object]:
    angles = np.linspace(0.0, 30.0, 31)
    cost = 5.0 + (angles - 12.0) ** 2 / 40.0
    condition = 2.0 + angles / 5.0
    d = _ring()
    sections = [{"pair": ("n_z", "p_dot"), "directions": d, "a_required": np.full(36, 0.5),
                 "a_attainable": {"initial": np.full(36, 0.8), "single": np.full(36, 1.1)}}]
    factors = {"initial": np.linspace(0.6, 3.0, 50), "single": np.linspace(0.9, 4.0, 50)}
    return {"sweep": (angles, cost, condition, 6.0, {"initial": (0.0, 8.6), "optimum": (12.0, 5.0)}),
            "sections": sections, "factors": factors}


def failure_rows() -> list[dict[str, object]]:
    def row(case, req, mn, fail):
        return {"case": case, "hover_possible": True, "hover_violation": 0.0, "required_scale": req, "disturbance_scale": 0.7,
                "min_margin": mn, "mean_margin": 0.5, "failure_percent": fail}

    return [row("nominal", 1.2, 0.3, 0.0), row("P1 off", 0.6, -0.2, 12.0), row("P2 off", 0.8, 0.1, 0.0)]


def convergence() -> tuple[dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]], np.ndarray]:
    n = np.arange(1, 21, dtype=float)
    x = (np.arange(20) % 3 > 0).astype(float)
    mean = np.cumsum(x) / n
    se = np.sqrt(np.maximum(np.cumsum(x**2) / n - mean**2, 0) * n / np.maximum(n - 1, 1) / n)
    return {"P(controllable), exact": (n, mean, se), "mean of min(m)": (n, 0.1 + 0.01 * mean, 0.01 * se)}, np.linspace(0.5, 1.0, 30)


def uncertainty_result():
    """A hand-made :class:`UncertaintyResult`: 12 samples, 8 directions."""
    from alloc.controllability.uncertainty import UncertaintyResult

    rng = np.random.default_rng(3)
    margins = rng.uniform(-0.1, 0.5, (12, 8))
    return UncertaintyResult(margins=margins, directions=np.eye(8, 3), samples=[{"mass": np.array([1.0])}] * 12,
                             sampler="lhs", seed=3, disturbance_scales=rng.uniform(1, 2, 12),
                             required_scales=rng.uniform(0.8, 1.5, 12), plant_name="made", parameters=("mass",))


def ams_set():
    from alloc.runtime.files import load_set

    return load_set("admire")


def compare_result(ams):
    from alloc.allocation import compare_allocators

    return compare_allocators(ams, methods=["pinv-clip", "direct"], n_demands=50, n_directions=20, repeats=1, n_angles=13)


def simulation(ams):
    from alloc.allocation.rate import simulate

    t = np.linspace(0.0, 1.0, 8)
    demands = 0.3 * np.column_stack([np.sin(2 * t), np.zeros_like(t), np.cos(t) - 1.0])
    return simulate(ams, demands, method="wls", rate_limits=np.full(ams.m, 5.0), dt=0.05), demands


@functools.cache
def _results() -> tuple[object, object, object, np.ndarray, object]:
    """The set, its comparison, a simulation with its demands, and a verification report (built once)."""
    from alloc.rays.verify import verify

    ams = ams_set()
    sim, demands = simulation(ams)
    report = verify(ams, n_directions=30, methods=["lp:highs", "hrep"], repeats=1, single_calls=5)
    return ams, compare_result(ams), sim, demands, report


def draw_calls() -> list[tuple[str, str, Callable[[object], object]]]:
    """``(name, "ax" or "fig", call)`` for every draw function: ``call(target)`` draws on the given axes or figure."""
    from alloc import plots

    v, sec, des, rows = verify_arrays(), rms_sections(), design_inputs(), failure_rows()
    curves, probability = convergence()
    ams, compared, sim, demands, report = _results()
    return [
        ("draw_scale_agreement", "fig", lambda f: plots.draw_scale_agreement(v["reference_name"], v["reference"], v["scales"],
                                                                            v["errors"], title="t", tolerances=v["tolerances"], fig=f)),
        ("draw_time_histogram", "ax", lambda a: plots.draw_time_histogram(v["times"], title="t", ax=a)),
        ("draw_error_histogram", "ax", lambda a: plots.draw_error_histogram(v["errors"], v["tolerances"], title="t", ax=a)),
        ("draw_verify", "fig", lambda f: plots.draw_verify(report, fig=f)),
        ("draw_rms_cross_sections", "fig", lambda f: plots.draw_rms_cross_sections(sec, title="t", fig=f)),
        ("draw_design_sweep", "ax", lambda a: plots.draw_design_sweep(*des["sweep"], title="t", ax=a)),
        ("draw_design_sections", "fig", lambda f: plots.draw_design_sections(des["sections"], title="t", fig=f)),
        ("draw_margin_cdf", "ax", lambda a: plots.draw_margin_cdf(des["factors"], title="t", ax=a)),
        ("draw_failure_cases", "fig", lambda f: plots.draw_failure_cases(rows, title="t", fig=f)),
        ("draw_uncertainty", "fig", lambda f: plots.draw_uncertainty(curves, probability, title="t", fig=f)),
        ("draw_uncertainty(result)", "fig", lambda f: plots.draw_uncertainty(uncertainty_result(), fig=f)),
        ("draw_compare", "fig", lambda f: plots.draw_compare(compared, ams, fig=f)),
        ("draw_ams", "fig", lambda f: plots.draw_ams(ams, fig=f)),
        ("draw_simulation", "fig", lambda f: plots.draw_simulation(sim, demands, fig=f)),
    ]


def plot_calls(out: Path) -> list[tuple[str, Callable[[], object]]]:
    """``(file name, call)`` for every plot function, each writing ``out / name``."""
    from alloc import plots

    v, sec, des, rows = verify_arrays(), rms_sections(), design_inputs(), failure_rows()
    curves, probability = convergence()
    ams, compared, sim, demands, _ = _results()
    return [
        ("scale.png", lambda: plots.plot_scale_agreement(v["reference_name"], v["reference"], v["scales"], v["errors"],
                                                         out / "scale.png", title="t", tolerances=v["tolerances"])),
        ("time.png", lambda: plots.plot_time_histogram(v["times"], out / "time.png", title="t")),
        ("error.png", lambda: plots.plot_error_histogram(v["errors"], v["tolerances"], out / "error.png", title="t")),
        ("rms.png", lambda: plots.plot_rms_cross_sections(sec, out / "rms.png", title="t")),
        ("sweep.png", lambda: plots.plot_design_sweep(*des["sweep"], out / "sweep.png", title="t")),
        ("sections.png", lambda: plots.plot_design_sections(des["sections"], out / "sections.png", title="t")),
        ("cdf.png", lambda: plots.plot_margin_cdf(des["factors"], out / "cdf.png", title="t")),
        ("failures.png", lambda: plots.plot_failure_cases(rows, out / "failures.png", title="t")),
        ("uncertainty.png", lambda: plots.plot_uncertainty(curves, probability, out / "uncertainty.png", title="t")),
        ("compare.png", lambda: plots.plot_compare(compared, ams, out / "compare.png")),
        ("ams.png", lambda: plots.plot_ams(ams, out / "ams.png")),
        ("simulate.png", lambda: plots.plot_simulation(sim, demands, out / "simulate.png")),
    ]
