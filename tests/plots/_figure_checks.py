"""Checks the figure tests share: the title inside the figure, drawing a figure again, box overlap, artists on axes."""

from __future__ import annotations

LONG = "a deliberately long title — " + " ".join(f"word{i}" for i in range(80))


def draw(fig):
    """Draw the figure again on an Agg canvas, as it was saved; returns the renderer."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def title_inside(fig) -> None:
    """The figure's title lies wholly inside the figure (nothing cut at either end or the top)."""
    renderer = draw(fig)
    box = fig.get_suptitle() and fig._suptitle.get_window_extent(renderer)
    assert box, "the figure has no title"
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width, (box, fig.bbox)
    assert box.y0 >= 0 and box.y1 <= fig.bbox.height, (box, fig.bbox)


def overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def artists(ax) -> int:
    """How many lines, patches and collections ``ax`` holds (its inset axes' not counted)."""
    return len(ax.lines) + len(ax.patches) + len(ax.collections)
