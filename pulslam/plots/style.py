"""What every pulslam figure shares: the colour-blind-safe palette, method colours and labels,
the map key, and one atomic writer for PNG, PDF and SVG.

The palette is Okabe & Ito's (2008) eight colours, distinguishable under the common forms of
colour blindness and in greyscale print. A method keeps its colour in every figure.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_with
from pulslam.errors import InvalidArgumentError

OKABE_ITO: dict[str, str] = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky_blue": "#56B4E9",
    "bluish_green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish_purple": "#CC79A7",
}
"""Okabe–Ito colours by name."""

METHOD_COLOURS: dict[str, str] = {
    "pul": OKABE_ITO["vermillion"],
    "frontier": OKABE_ITO["blue"],
    "rrt": OKABE_ITO["bluish_green"],
    "dasl": OKABE_ITO["orange"],
    "oracle": OKABE_ITO["black"],
    "policy": OKABE_ITO["reddish_purple"],
}
"""Fixed colour of each built-in method (other names take the remaining colours in turn)."""

TRUE_PATH_COLOUR = OKABE_ITO["blue"]
ESTIMATED_PATH_COLOUR = OKABE_ITO["orange"]

FIGURE_FORMATS = ("png", "pdf", "svg")
"""File formats every drawing command accepts."""

MAP_GREYS = {"unknown": 0.80, "free": 1.0, "occupied": 0.0}
"""Grey level of each occupancy-grid state (the map key)."""


def method_colours(methods: Iterable[str]) -> dict[str, str]:
    """A colour per method: its fixed one when it has one, else the next palette colour no
    method of this figure uses (yellow last: it is faint on white)."""
    names = list(methods)
    fixed = {METHOD_COLOURS[n] for n in names if n in METHOD_COLOURS}
    spare = [c for c in OKABE_ITO.values() if c not in fixed and c != OKABE_ITO["yellow"]]
    spare = [*spare, OKABE_ITO["yellow"]]
    out: dict[str, str] = {}
    k = 0
    for name in names:
        colour = METHOD_COLOURS.get(name)
        if colour is None or colour in out.values():
            colour = spare[k % len(spare)]
            k += 1
        out[name] = colour
    return out


def method_label(method: str, labels: Mapping[str, str] | None = None) -> str:
    """The label of ``method``: ``labels[method]`` when given, else its display name."""
    if labels and method in labels:
        return labels[method]
    from pulslam.evaluation.spec import METHOD_LABELS

    return METHOD_LABELS.get(method, method)


def parse_labels(text: str | None) -> dict[str, str]:
    """``"pul=PUL-SLAM,frontier=Frontier"`` → ``{"pul": "PUL-SLAM", …}``.

    Raises:
        InvalidArgumentError: an entry is not ``method=label``.
    """
    if not text:
        return {}
    out: dict[str, str] = {}
    for part in text.split(","):
        name, sep, label = part.partition("=")
        if not sep or not name.strip() or not label.strip():
            raise InvalidArgumentError(
                f"labels: {part!r} is not method=label (e.g. pul=PUL-SLAM,frontier=Frontier)")
        out[name.strip()] = label.strip()
    return out


def check_format(fmt: str, name: str = "fmt") -> str:
    """``fmt`` lower-cased if it is one of :data:`FIGURE_FORMATS`, else an error naming
    ``name`` (the parameter or flag)."""
    value = str(fmt).lower().lstrip(".")
    if value not in FIGURE_FORMATS:
        raise InvalidArgumentError(f"{name} {fmt!r}: use one of {', '.join(FIGURE_FORMATS)}")
    return value


def check_dpi(dpi: int, name: str = "dpi") -> int:
    """``dpi`` if it is a sensible raster resolution (20–2400), else an error naming
    ``name``."""
    if isinstance(dpi, bool) or not isinstance(dpi, int | np.integer) or not 20 <= dpi <= 2400:
        raise InvalidArgumentError(f"{name} {dpi!r}: use an integer from 20 to 2400")
    return int(dpi)


def figure_format(path: str | os.PathLike[str]) -> str:
    """The format named by ``path``'s suffix (``png`` when it has none it knows)."""
    suffix = Path(path).suffix.lower().lstrip(".")
    return suffix if suffix in FIGURE_FORMATS else "png"


def save_figure(fig: Any, path: str | os.PathLike[str], dpi: int = 150) -> Path:
    """Write ``fig`` atomically to ``path`` in the format of its suffix; return the path.

    Vector formats (PDF, SVG) keep text as text and ignore ``dpi`` except for images inside.
    """
    import matplotlib

    fmt = figure_format(path)
    # a fixed salt keeps SVG element ids (hence bytes) equal across re-draws of the same data
    with matplotlib.rc_context({"svg.hashsalt": "pulslam"}):
        write_with(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi,
                                                 metadata=_metadata(fmt)))
    return Path(path)


def _metadata(fmt: str) -> dict[str, Any] | None:
    # A fixed date keeps PDF/SVG bytes equal across re-draws of the same data.
    if fmt == "pdf":
        return {"CreationDate": None, "ModDate": None}
    if fmt == "svg":
        return {"Date": None}
    return None


def new_figure(width: float, height: float, **kwargs: Any) -> Any:
    """A matplotlib ``Figure`` that needs no display (Agg canvas)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), **kwargs)
    FigureCanvasAgg(fig)
    return fig


def map_key_handles() -> list[Any]:
    """Legend handles of the map key: free, unknown and occupied cells."""
    from matplotlib.patches import Patch

    return [Patch(facecolor=str(MAP_GREYS[k]), edgecolor="0.4", linewidth=0.5, label=f"{k}")
            for k in ("free", "unknown", "occupied")]


def legend_below(fig: Any, handles: list[Any], ncol: int | None = None) -> Any:
    """One legend for the whole figure, centred below the panels (never over the data)."""
    if not handles:
        return None
    return fig.legend(handles=handles, loc="outside lower center",
                      ncol=ncol or min(len(handles), 6), fontsize=8, frameon=False)
