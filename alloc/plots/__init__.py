"""Every figure alloc draws, on matplotlib's object API: the user's backend is never switched.

Each figure has two forms.  ``draw_<subject>(..., ax=None)`` (one panel)
or ``draw_<subject>(..., fig=None)`` (several) draws on the axes or figure
given, or on a new standalone :class:`matplotlib.figure.Figure` (made
directly, never through pyplot), and returns it.  ``plot_<subject>(...,
path, ...)`` draws the same on a new figure, writes it as a PNG with
:func:`save_figure` and returns the figure.  Where a result object exists,
its draw function takes it:

=================== ===================================== ==========================================
module              draws                                 from
=================== ===================================== ==========================================
``verify``          λ agreement, time per call, errors    :class:`~alloc.rays.verify.VerifyReport`
``rms``             the paper's figure 5                  :class:`~alloc.controllability.rms.RMSResult`
``design``          sweep, sections, margin CDF           :class:`~alloc.design.study.DesignStudy`
``failures``        the failure cases against nominal     :class:`~alloc.controllability.failures.FailureAnalysis`
``uncertainty``     Monte Carlo convergence               :class:`~alloc.controllability.uncertainty.UncertaintyResult`
``compare``         allocators' reach and coverage        :class:`~alloc.allocation.compare.CompareResult`
``ams``             the set, 3-D view and sections        :class:`~alloc.geometry.ams.AttainableMomentSet`
``simulation``      a rate-limited run                    :class:`~alloc.allocation.rate.SimulationResult`
=================== ===================================== ==========================================

The names below are imported from their module on first use, so importing
this package loads neither matplotlib nor any figure module.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:
    from ._common import CHANNEL_DISPLAY, FIGURE_DPI, save_figure
    from .ams import draw_ams, plot_ams
    from .compare import ALLOCATOR_COLOURS, draw_compare, plot_compare
    from .design import (
        draw_design_sections,
        draw_design_study,
        draw_design_sweep,
        draw_margin_cdf,
        plot_design_sections,
        plot_design_sweep,
        plot_margin_cdf,
    )
    from .failures import draw_failure_cases, plot_failure_cases
    from .rms import RMS_ZOOM_GAIN, RMS_ZOOM_MIN_GAIN, draw_rms_cross_sections, plot_rms_cross_sections
    from .simulation import draw_simulation, plot_simulation
    from .uncertainty import draw_uncertainty, plot_uncertainty
    from .verify import (
        ERROR_FLOOR,
        METHOD_COLOURS,
        draw_error_histogram,
        draw_scale_agreement,
        draw_time_histogram,
        draw_verify,
        plot_error_histogram,
        plot_scale_agreement,
        plot_time_histogram,
    )

_EXPORTS: dict[str, tuple[str, ...]] = {
    "._common": ("CHANNEL_DISPLAY", "FIGURE_DPI", "save_figure"),
    ".verify": ("ERROR_FLOOR", "METHOD_COLOURS", "draw_error_histogram", "draw_scale_agreement", "draw_time_histogram",
                "draw_verify", "plot_error_histogram", "plot_scale_agreement", "plot_time_histogram"),
    ".rms": ("RMS_ZOOM_GAIN", "RMS_ZOOM_MIN_GAIN", "draw_rms_cross_sections", "plot_rms_cross_sections"),
    ".design": ("draw_design_sections", "draw_design_study", "draw_design_sweep", "draw_margin_cdf", "plot_design_sections",
                "plot_design_sweep", "plot_margin_cdf"),
    ".failures": ("draw_failure_cases", "plot_failure_cases"),
    ".uncertainty": ("draw_uncertainty", "plot_uncertainty"),
    ".compare": ("ALLOCATOR_COLOURS", "draw_compare", "plot_compare"),
    ".ams": ("draw_ams", "plot_ams"),
    ".simulation": ("draw_simulation", "plot_simulation"),
}

__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
