"""The IRI-per-segment figure: one panel per wheel, the estimate's IRI as bars along the road.

Drawn on its own Agg canvas like every figure of :mod:`modelgen.analysis.figures`; the reference's
IRI (the truth or a profilometer's) is drawn as a black step line over the same segments.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from modelgen.analysis.figures import new_figure
from modelgen.analysis.roughness import WheelRoughness

__all__ = ["plot_iri_segments"]


def plot_iri_segments(wheels: Sequence[WheelRoughness], *, reference_label: str = "reference",
                      estimate_label: str = "estimate",
                      title: str = "IRI per segment (ASTM E1926, m/km)") -> Figure:
    """IRI (m/km) per segment along each wheel's path (m), estimate vs reference.

    Parameters
    ----------
    wheels : sequence of WheelRoughness
        One panel each (:func:`modelgen.analysis.roughness.wheel_roughness`).
    reference_label, estimate_label : str
        Legend entries.
    title : str

    Returns
    -------
    Figure
    """
    columns = 2 if len(wheels) > 1 else 1
    rows = -(-len(wheels) // columns)
    fig = new_figure(12.0, 2.4 * rows + 0.9, rows, columns)
    fig.suptitle(title, y=1.0 - 0.12 / fig.get_figheight(), va="top")
    top = max(max(float(np.nanmax(w.iri.iri_m_per_km)), float(np.nanmax(w.reference_at()))
                  if w.reference is not None else 0.0) for w in wheels)
    for k, w in enumerate(wheels):
        ax = fig.add_subplot(rows, columns, k + 1)
        starts, ends = w.iri.start_m, w.iri.end_m
        ax.bar(starts, w.iri.iri_m_per_km, width=ends - starts, align="edge", color="C0",
               alpha=0.75, edgecolor="white", linewidth=0.5, label=estimate_label)
        if w.reference is not None:
            ref = w.reference_at()
            edges = np.append(starts, ends[-1])
            ax.stairs(ref, edges, color="black", linewidth=1.4, label=reference_label)
        ax.set_ylim(0.0, 1.15 * top if top > 0 else 1.0)
        ax.set_title(f"{w.wheel} ({w.track} track): {w.iri.overall_m_per_km:.2f} m/km, "
                     f"ISO 8608 class {w.iso_class}", loc="left", fontsize="medium")
        ax.set_xlabel("road position (m)")
        ax.set_ylabel("IRI (m/km)")
        ax.grid(True, axis="y", alpha=0.3)
        if k == 0:
            ax.legend(loc="lower right", fontsize="x-small")
    return fig
