"""The object API of :mod:`alloc.plots`: the user's backend untouched, no pyplot, each draw function on the caller's axes.

The backend tests run in a fresh interpreter, so what they see is what
importing and drawing do, not what another test left behind.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from _figure_checks import artists
from _figure_inputs import draw_calls

HERE = Path(__file__).resolve().parent


def _run(code: str, tmp_path: Path) -> str:
    out = subprocess.run([sys.executable, "-c", code, str(HERE), str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_importing_the_package_and_its_modules_loads_no_matplotlib(tmp_path):
    code = ("import sys, alloc.plots as p\n"
            "import alloc.plots.verify, alloc.plots.rms, alloc.plots.design, alloc.plots.failures, alloc.plots.uncertainty\n"
            "import alloc.plots.compare, alloc.plots.ams, alloc.plots.simulation\n"
            "assert callable(p.plot_compare) and callable(p.draw_verify)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib'))")
    assert _run(code, tmp_path).strip() == "[]"


def test_drawing_and_saving_every_figure_leaves_the_backend_and_pyplot_alone(tmp_path):
    """With the svg backend chosen, every plot_ and draw_ function runs: the backend stays svg, pyplot is never
    imported (so no figure manager exists), and every file written is a PNG."""
    code = """
import sys
sys.path.insert(0, sys.argv[1])
from pathlib import Path
import matplotlib
matplotlib.use('svg')
from _figure_inputs import draw_calls, plot_calls
from matplotlib.figure import Figure
out = Path(sys.argv[2])
names = []
for name, call in plot_calls(out):
    call()
    assert (out / name).read_bytes()[:8] == b'\\x89PNG\\r\\n\\x1a\\n', name
    names.append(name)
for name, kind, call in draw_calls():
    fig = Figure()
    call(fig.subplots() if kind == 'ax' else fig)
    names.append(name)
print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules, len(names))
"""
    backend, pyplot, count = _run(code, tmp_path).split()
    assert backend == "svg"
    assert pyplot == "False"
    assert int(count) == 12 + len(draw_calls())


CALLS = draw_calls()


@pytest.mark.parametrize(("name", "kind", "call"), CALLS, ids=[c[0] for c in CALLS])
def test_each_draw_function_draws_on_what_it_is_given_and_returns_it(name, kind, call):
    from matplotlib.figure import Figure

    fig = Figure()
    if kind == "ax":
        ax, spare = fig.subplots(1, 2)
        assert call(ax) is ax, name
        assert artists(ax) > 0 and artists(spare) == 0, name
        assert not fig.legends and fig.get_suptitle() == "", name  # the caller's figure-level title and legends stay theirs
    else:
        left, right = fig.subfigures(1, 2)
        assert call(right) is right, name
        assert not left.axes and right.axes, name
        assert sum(artists(a) for a in right.axes) > 0, name
    # and on its own figure, a standalone one that pyplot does not know
    own = call(None)
    target = own.figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    assert isinstance(target, Figure) and isinstance(target.canvas, FigureCanvasAgg) and target.canvas.manager is None, name
