"""One consistent look for every figure of the report: rcParams, colours, line styles, run labels, saving.

Colours are the Okabe–Ito colour-blind-safe palette. Conventions used in every figure:

- contact model → colour (Hooke blue, Hertz vermilion) in the dry study;
- moisture → colour in the wet study (dry black, one colour per suction);
- density → line style / marker fill (dense: solid line, filled marker; loose: dashed line, open marker).
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

import matplotlib

matplotlib.use("Agg")  # files only, never a display
import matplotlib.pyplot as plt  # noqa: E402

from ftmodes import files, layout  # noqa: E402

RC_PARAMS: dict[str, Any] = {
    "figure.dpi": 100,
    "savefig.dpi": 200,
    "savefig.bbox": "tight",
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 7,
    "legend.frameon": False,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.color": "0.88",
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.3,
    "lines.markersize": 4,
    "pdf.fonttype": 42,  # editable text in the PDFs
    "mathtext.default": "regular",
}

OKABE_ITO = {
    "black": "#000000", "orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73",
    "yellow": "#F0E442", "blue": "#0072B2", "vermilion": "#D55E00", "purple": "#CC79A7",
}
MODEL_COLOURS = {"hooke": OKABE_ITO["blue"], "hertz": OKABE_ITO["vermilion"]}
DRY_COLOUR = OKABE_ITO["black"]
# Suctions in ascending order take these colours in turn (yellow is left out: too pale on white).
SUCTION_COLOURS = [OKABE_ITO[c] for c in ("green", "purple", "orange", "sky", "blue", "vermilion")]
DENSITY_LINESTYLES = {"dense": "-", "loose": "--"}
QUANTITY_MARKERS = {"overlap": "s", "normal_force": "o", "tangential_force": "^"}
MODEL_MARKERS = {"hooke": "o", "hertz": "s"}

MODEL_NAMES = {"hooke": "Hooke", "hertz": "Hertz"}
QUANTITY_LABELS = {
    "overlap": r"normalised overlap $\delta_n/\bar{\delta}_n$ (–)",
    "normal_force": r"normalised normal force $F_n/\bar{F}_n$ (–)",
    "tangential_force": r"normalised tangential force $F_t/\bar{F}_t$ (–)",
    "normal_force_elastic": r"normalised normal force without dashpot $F_n^{el}/\bar{F}_n^{el}$ (–)",
}
QUANTITY_SHORT = {"overlap": "overlaps", "normal_force": "normal forces", "tangential_force": "tangential forces",
                  "normal_force_elastic": "normal forces without their dashpot part"}
STATE_NAMES = {"initial": "initial state", "critical": "critical state"}


@contextlib.contextmanager
def report_style():
    """Context in which every report figure is drawn."""
    with plt.rc_context(RC_PARAMS):
        yield


def is_wet(desc: Mapping[str, Any]) -> bool:
    return str(desc.get("moisture", "dry")) == "wet"


def suction_of(desc: Mapping[str, Any]) -> float | None:
    value = desc.get("suction_kpa")
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(value) or not is_wet(desc) else value


def bridge_law_of(desc: Mapping[str, Any]) -> str | None:
    """The bridge law of a wet run (``capillary.model``; a description without one is the paper's toroidal
    law), None for a dry run."""
    if not is_wet(desc):
        return None
    law = desc.get("capillary_model")
    return str(law) if isinstance(law, str) and law else layout.DEFAULT_BRIDGE_LAW


def suction_colours(suctions: Iterable[float]) -> dict[float, str]:
    """A fixed colour per suction: the same suction gets the same colour in every wet figure."""
    return {s: SUCTION_COLOURS[i % len(SUCTION_COLOURS)] for i, s in enumerate(sorted(set(suctions)))}


def moisture_label(desc: Mapping[str, Any]) -> str:
    suction = suction_of(desc)
    return "dry" if suction is None else f"wet, s = {suction:g} kPa"


def condition_label(desc: Mapping[str, Any], omit: Iterable[str] = ()) -> str:
    """'Hertz, narrow, dense, wet, s = 20 kPa' — the parts in ``omit`` (constant in the panel) left out."""
    omit = set(omit)
    parts = []
    if "contact_model" not in omit:
        parts.append(MODEL_NAMES.get(str(desc.get("contact_model")), str(desc.get("contact_model"))))
    for key in ("psd", "density"):
        if key not in omit:
            parts.append(str(desc.get(key)))
    if "moisture" not in omit:
        parts.append(moisture_label(desc))
    return ", ".join(parts)


#: every figure is written in each of these formats (PNG for the Snakemake report, PDF for print)
SAVE_FORMATS: tuple[str, ...] = ("png", "pdf")


@contextlib.contextmanager
def atomic_output(path: str | Path):
    """A temporary name beside ``path`` (same suffix) to write to; renamed to ``path`` when the block ends
    without an error, removed otherwise: a report killed or failing mid-write leaves no partial file under
    an output's name."""
    path = Path(path)
    temporary = files.temporary_beside(path, f".{path.stem}.", f".tmp{path.suffix}")
    try:
        yield Path(temporary)
        os.replace(temporary, path)
    finally:
        Path(temporary).unlink(missing_ok=True)


def write_text_atomic(path: str | Path, text: str) -> None:
    with atomic_output(path) as temporary:
        temporary.write_text(text)


def _layout_once(fig):
    """Lay ``fig`` out once for every format it is saved in and return the box to save (savefig's
    ``bbox_inches``): the tight box of :rc:`savefig.bbox` padded by :rc:`savefig.pad_inches`, or the rc value
    itself when it is not "tight". Left to savefig, a tight box and a layout engine (also the placeholder
    that ``tight_layout()`` leaves) cost a full text layout before each format, about as much as drawing
    the figure; here it is done once and the engine's result kept."""
    bbox, dpi = matplotlib.rcParams["savefig.bbox"], matplotlib.rcParams["savefig.dpi"]
    # at the saving resolution, as savefig lays out: text extents (in inches) depend slightly on it
    figure_dpi, fig.dpi = fig.dpi, fig.dpi if dpi == "figure" else dpi
    try:
        fig.draw_without_rendering()  # runs the layout engine, places ticks and texts
        if bbox == "tight":
            bbox = fig.get_tightbbox().padded(matplotlib.rcParams["savefig.pad_inches"])
    finally:
        fig.dpi = figure_dpi
    # no engine left (not even the placeholder of "none"), so that savefig does not lay it out again
    fig.set_layout_engine(None)
    return bbox


def save_figure(fig, directory: str | Path, name: str) -> list[Path]:
    """Write ``name``.png and ``name``.pdf into ``directory`` (each under a temporary name, then renamed);
    return the paths and close the figure."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = [directory / f"{name}.{ext}" for ext in SAVE_FORMATS]
    bbox = _layout_once(fig)
    for path, ext in zip(paths, SAVE_FORMATS):
        with atomic_output(path) as temporary:
            fig.savefig(temporary, format=ext, bbox_inches=bbox)
    plt.close(fig)
    return paths
