"""The look shared by every soarlab figure, and an atomic PNG writer.

Figures are built on ``matplotlib.figure.Figure`` with an Agg canvas attached directly, so nothing here
touches pyplot's global state or selects a backend; the style is applied through ``rc_context`` and is
restored when the block ends.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Final

import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from soarlab.errors import ParameterError, check_positive

DEFAULT_DPI: Final = 150.0

PAPER_RC: Final = {
    "font.size": 10.0,
    "axes.titlesize": 11.0,
    "axes.labelsize": 10.0,
    "xtick.labelsize": 9.0,
    "ytick.labelsize": 9.0,
    "legend.fontsize": 8.5,
    "legend.framealpha": 0.85,
    "figure.titlesize": 12.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.1,
    "savefig.facecolor": "white",
    "figure.facecolor": "white",
}
"""rcParams applied while a figure is built and saved."""

COLOURS: Final = {
    "altitude": "#1f4e79",
    "positive": "#2e8b57",
    "negative": "#c0392b",
    "updraft": "#d35400",
    "zdot": "#1f77b4",
    "mu": "#9467bd",
    "radius": "#2c3e50",
    "guard": "#f1c40f",
    "arena": "#7f8c8d",
    "thermal": "#138d75",
    "start": "#27ae60",
    "end": "#c0392b",
}


@contextlib.contextmanager
def paper_style() -> Iterator[None]:
    """Apply ``PAPER_RC`` for the duration of the block (rcParams are read when artists are made)."""
    with matplotlib.rc_context(PAPER_RC):
        yield


def new_figure(size_in: tuple[float, float], dpi: float = DEFAULT_DPI) -> Figure:
    """A constrained-layout Figure of ``size_in`` inches with its own Agg canvas (no pyplot)."""
    width_in = check_positive("size_in[0]", size_in[0])
    height_in = check_positive("size_in[1]", size_in[1])
    figure = Figure(figsize=(width_in, height_in), dpi=check_positive("dpi", dpi), layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def save_png_atomic(figure: Figure, out_path: str | os.PathLike[str]) -> Path:
    """Write ``figure`` as a PNG at ``out_path`` and return the path.

    The PNG is rendered to a temporary file in the destination directory and moved into place with
    ``os.replace``, so a reader sees either the old file or the complete new one, never a partial one.
    The pixel size is exactly ``figsize * dpi`` (no tight bounding box).
    """
    path = Path(out_path)
    if path.suffix.lower() != ".png":
        raise ParameterError(f"out_path: expected a path ending in .png, got {str(out_path)!r}")
    if not path.parent.is_dir():
        raise ParameterError(f"out_path: directory {str(path.parent)!r} does not exist")
    handle, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".png.tmp", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            figure.savefig(stream, format="png", dpi=figure.dpi)
        os.chmod(tmp_name, 0o644)  # mkstemp makes 0600; a figure is meant to be shared
        os.replace(tmp_name, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        raise
    return path
