"""The HTML page of a report: the answer first, figures before tables, numbers as they mean.

:func:`render` turns a :class:`Page` (everything :func:`modelgen.analysis.report.write_report`
computed) into one self-contained HTML document: no script, no stylesheet or image from another
file or the network (figures are base64 ``data:`` URIs). Layout, top to bottom:

1. the summary: how good the estimate is (against the reference when there is one, and the
   truth-free sensor gap always), how rough the road is per wheel track (IRI of the whole drive,
   ISO 8608 class in words, the worst segment) and the peak dynamic wheel loads and load transfer;
2. the figures, the IRI per segment first;
3. the tables: IRI per segment, accuracy, sensor gaps, input, estimators, versions; detail
   tables folded in ``<details>``.

Numbers are rounded to what they mean: mm to 0.01, dB to 0.1, IRI to 0.01 m/km, correlation to
4 digits, the sensor gap to 0.1 %. Every header names its unit. The layout is responsive (one
column on a phone) and wide tables scroll inside their own box, never the page.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from modelgen.analysis.roughness import CLASS_WORDS, WheelRoughness
from modelgen.analysis.sensor_gap import SensorGap
from modelgen.metrics.iri import BASE_LENGTH

__all__ = ["Page", "render"]


@dataclass
class Page:
    """What the page shows (built by :func:`modelgen.analysis.report.write_report`).

    Attributes
    ----------
    title, description : str
    reference_label : str or None
        ``"truth"``, ``"reference"`` or None (no reference: the truth-free score only).
    primary : str
        The estimator the summary's road and loads figures are of.
    shown : sequence of str
        The estimators of the report (its figures and the summary's quality table).
    accuracy : mapping of estimator to its metrics (``rms_mm``, ``corr``, ``band_db``,
        ``plates_err_mm``, ``per_wheel``), possibly empty
    gaps : mapping of estimator to SensorGap, possibly empty
    gap_note : str
        Why there is no sensor gap, when ``gaps`` is empty.
    roughness : list of WheelRoughness
        The primary estimate's, per wheel.
    loads : list of (wheel, static N, peak dynamic N, true peak dynamic N or None)
    transfer : list of (axle, peak |LTR|, true peak |LTR| or None)
    figures : mapping of file name to (PNG bytes, caption)
    inputs : rows (item, value) of the input table; ``folded``: (title, header, rows) tables
    estimators : rows (name, method, scheme, core)
    versions : mapping of package to version
    segment_m, run_in_m : float
    gap_units : mapping of channel to its SI unit (``m``, ``rad``, ``m/s``, ``rad/s``,
        ``m/s^2``, ``rad/s^2``); the per-channel sensor-gap table shows each row in the unit
        it names (mm, mrad, mm/s, ... for the small ones)
    """

    title: str
    description: str
    reference_label: str | None
    primary: str
    shown: Sequence[str]
    accuracy: Mapping[str, Mapping[str, Any]]
    gaps: Mapping[str, SensorGap]
    gap_note: str
    roughness: Sequence[WheelRoughness]
    loads: Sequence[tuple[str, float, float, float | None]]
    transfer: Sequence[tuple[str, float, float | None]]
    figures: Mapping[str, tuple[bytes, str]]
    inputs: Sequence[tuple[str, Any]]
    estimators: Sequence[Sequence[Any]]
    versions: Mapping[str, str]
    segment_m: float = 100.0
    run_in_m: float = 100.0
    folded: Sequence[tuple[str, Sequence[str], Sequence[Sequence[Any]]]] = field(
        default_factory=list)
    gap_units: Mapping[str, str] = field(default_factory=dict)


# ----------------------------------------------------------------------------- numbers
def _num(value: Any, digits: int, signed: bool = False) -> str:
    if value is None:
        return "–"
    v = float(value)
    if not math.isfinite(v):
        return "n/a"
    return f"{v:+.{digits}f}" if signed else f"{v:.{digits}f}"


def mm(value_mm: Any) -> str:
    """A length already in mm, to 0.01 mm."""
    return _num(value_mm, 2)


def db(value: Any) -> str:
    """A level difference in dB, to 0.1 dB, signed."""
    return _num(value, 1, signed=True)


def iri(value: Any) -> str:
    """An IRI in m/km, to 0.01 m/km."""
    return _num(value, 2)


def corr(value: Any) -> str:
    """A correlation, to 4 digits."""
    return _num(value, 4)


def percent(fraction: Any) -> str:
    """A fraction as a percentage, to 0.1 %."""
    return "–" if fraction is None else _num(100.0 * float(fraction), 1)


#: SI unit -> (factor, display unit): lengths and angles of sensor gaps are small.
_DISPLAY = {"m": (1e3, "mm"), "rad": (1e3, "mrad"), "m/s": (1e3, "mm/s"),
            "rad/s": (1e3, "mrad/s"), "m/s^2": (1.0, "m/s^2"), "rad/s^2": (1.0, "rad/s^2")}


def display_unit(si_unit: str) -> tuple[float, str]:
    """(factor, unit) a value in ``si_unit`` is shown in; an unknown unit is shown as it is,
    with the unit ``SI`` (the channel's own)."""
    return _DISPLAY.get(si_unit, (1.0, si_unit or "SI"))


def general(value: Any) -> str:
    """Any other value: 4 significant digits for floats, lists joined."""
    if value is None:
        return "–"
    if isinstance(value, bool | str):
        return str(value)
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return "n/a" if not math.isfinite(value) else f"{float(value):.4g}"
    if isinstance(value, Mapping):
        return "; ".join(f"{k}: {general(v)}" for k, v in value.items())
    if isinstance(value, Sequence | np.ndarray):
        return ", ".join(general(v) for v in value)
    return str(value)


def _kn(newton: float | None) -> str:
    return "–" if newton is None else _num(float(newton) / 1e3, 2)


# ----------------------------------------------------------------------------- HTML pieces
_e = html.escape


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]], cls: str = "") -> str:
    """A table in its own horizontally scrolling box; cells that are not str go through
    :func:`general`."""
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(
        f"<td>{_e(c if isinstance(c, str) else general(c))}</td>" for c in row) + "</tr>"
                   for row in rows)
    attr = f' class="{_e(cls)}"' if cls else ""
    return (f'<div class="scroll"><table{attr}><thead><tr>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table></div>\n")


def _details(summary: str, inner: str, open_: bool = False) -> str:
    return (f"<details{' open' if open_ else ''}><summary>{_e(summary)}</summary>\n{inner}"
            "</details>\n")


def _worst_plate(metrics: Mapping[str, Any]) -> float | None:
    plates = metrics.get("plates_err_mm") or []
    return max(plates) if plates else None


def _class_words(letter: str | None) -> str:
    return "–" if letter is None else f"{letter} ({CLASS_WORDS.get(letter, '?')})"


# ----------------------------------------------------------------------------- sections
def _lead(p: Page) -> str:
    """The two sentences of the first screen: how rough, how good."""
    tracks: dict[str, list[WheelRoughness]] = {}
    for w in p.roughness:
        tracks.setdefault(w.track, []).append(w)
    rough = "; ".join(
        f"{track} track {iri(np.mean([w.iri.overall_m_per_km for w in ws]))} m/km, ISO 8608 "
        f"class {_class_words(ws[0].iso_class)}" for track, ws in tracks.items())
    parts = [f"<p class=\"lead\"><b>How rough is this road?</b> IRI {rough} (estimated by "
             f"{_e(p.primary)}, mean of the wheels on each track).</p>\n"]
    good = [f"<b>How good is this estimate?</b> {_e(p.primary)}"]
    m = p.accuracy.get(p.primary)
    if m and p.reference_label:
        worst = _worst_plate(m)
        good.append(f": {mm(m.get('rms_mm'))} mm RMS error against the {p.reference_label} "
                    f"(0.5-50 m wavelengths), correlation {corr(m.get('corr'))}"
                    + (f", worst plate height error {mm(worst)} mm" if worst is not None
                       else ""))
    gap = p.gaps.get(p.primary)
    if gap is not None:
        good.append(f"{';' if len(good) > 1 else ':'} the vehicle model driven over the "
                    f"estimated road predicts the sensors to within {percent(gap.score)} % "
                    "(median sensor gap)")
    if not p.reference_label:
        good.append(". No reference profile was given: the sensor gap is the only score of "
                    "this estimate, and it scores the road and the vehicle parameters together")
    parts.append(f'<p class="lead">{"".join(good)}.</p>\n')
    return "".join(parts)


def _quality_table(p: Page) -> str:
    names = list(p.shown)
    header = ["estimator"]
    if p.reference_label:
        header += ["RMS (mm)", "corr. (-)", "worst plate (mm)"]
    if p.gaps:
        header += ["sensor gap (%)"]
    rows = []
    for name in names:
        m = p.accuracy.get(name) or {}
        row = [name]
        if p.reference_label:
            if "diverged" in m:
                rows.append([name, "diverged", "–", "–", *(["–"] if p.gaps else [])])
                continue
            row += [mm(m.get("rms_mm")), corr(m.get("corr")), mm(_worst_plate(m))]
        if p.gaps:
            g = p.gaps.get(name)
            row.append(percent(g.score) if g is not None else "–")
        rows.append(row)
    note = ("" if p.gaps else f"<p class=\"note\">{_e(p.gap_note)}</p>\n")
    others = len(set(p.accuracy) - set(names))
    if others:
        note += (f"<p class=\"note\">{others} more estimator(s) in "
                 "<a href=\"#accuracy\">Accuracy</a>.</p>\n")
    return _table(header, rows, "quality") + note


def _road_table(p: Page) -> str:
    ref = p.reference_label
    header = ["track", "wheel", "IRI (m/km)", *([f"{ref} (m/km)"] if ref else []),
              "ISO 8608 class", f"roughest {p.segment_m:g} m (m/km at m)"]
    rows = []
    for w in sorted(p.roughness, key=lambda w: w.track):
        a, b, v = w.worst
        rows.append([w.track, w.wheel, iri(w.iri.overall_m_per_km),
                     *([iri(w.reference.overall_m_per_km) if w.reference else "–"] if ref
                       else []),
                     _class_words(w.iso_class), f"{iri(v)} at {a:.0f}-{b:.0f}"])
    return _table(header, rows, "road")


def _loads_table(p: Page) -> str:
    if not p.loads:
        return "<p class=\"note\">No tyre parameters: no wheel loads.</p>\n"
    truth = any(t is not None for *_, t in p.loads)
    header = ["wheel", "static (kN)", "peak dynamic (kN)", "of static (%)",
              *(["true peak (kN)"] if truth else [])]
    rows = [[w, _kn(s), _kn(d), percent(d / s if s else None), *([_kn(t)] if truth else [])]
            for w, s, d, t in p.loads]
    out = _table(header, rows, "loads")
    if p.transfer:
        truth = any(t is not None for *_, t in p.transfer)
        out += _table(["axle", "peak |LTR| (-)", *(["true peak (-)"] if truth else [])],
                      [[a, _num(v, 3), *([_num(t, 3)] if truth else [])]
                       for a, v, t in p.transfer], "transfer")
    return out


def _summary(p: Page) -> str:
    return ('<section class="summary" id="summary">\n<h2>Summary</h2>\n' + _lead(p)
            + '<div class="cards">\n'
            + '<div class="card wide"><h3>Road roughness</h3>\n' + _road_table(p) + "</div>\n"
            + '<div class="card"><h3>Estimate quality</h3>\n' + _quality_table(p) + "</div>\n"
            + '<div class="card"><h3>Wheel loads</h3>\n' + _loads_table(p) + "</div>\n"
            + f"</div>\n<p class=\"note\">Peaks and gaps leave out the first {p.run_in_m:g} m "
            "(at most a fifth of the drive): the estimators' start-up.</p>\n</section>\n")


def _figures(p: Page) -> str:
    parts = ["<h2>Figures</h2>\n"]
    for name, (data, caption) in p.figures.items():
        uri = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
        parts.append(f'<figure><img src="{uri}" alt="{_e(name)}">'
                     f"<figcaption>{_e(caption)}</figcaption></figure>\n")
    return "".join(parts)


def _iri_section(p: Page) -> str:
    w0 = p.roughness[0]
    ma = "with" if w0.iri.moving_average else "without"
    rule = ("the sum over the samples of ASTM E1926" if w0.iri.integration == "samples" else
            "the exact integral over the piecewise-linear profile (irregular spacing)")
    parts = [f'<h2 id="iri">IRI per segment</h2>\n<p>International Roughness Index by ASTM '
             f"E1926: the golden quarter car at 80 km/h over each wheel's estimated profile in "
             f"road position, {ma} the {BASE_LENGTH * 1e3:.0f} mm moving average, {rule}, "
             f"{p.segment_m:g} m segments from the wheel's first sample; the same numbers as "
             f"<code>modelgen iri --segment {p.segment_m:g}</code> on that profile.</p>\n"]
    ref = p.reference_label
    for k, w in enumerate(p.roughness):
        ref_at = w.reference_at()
        header = ["from (m)", "to (m)", "IRI (m/km)",
                  *([f"{ref} IRI (m/km)", "difference (m/km)"] if ref else [])]
        rows = []
        for i, (a, b, v) in enumerate(zip(w.iri.start_m, w.iri.end_m, w.iri.iri_m_per_km,
                                          strict=True)):
            extra = [iri(ref_at[i]), _num(v - ref_at[i], 2, signed=True)] if ref else []
            rows.append([f"{a:.2f}", f"{b:.2f}", iri(v), *extra])
        title = (f"{w.wheel} ({w.track} track): {iri(w.iri.overall_m_per_km)} m/km over "
                 f"{w.iri.start_m[0]:.2f} to {w.iri.end_m[-1]:.2f} m, {len(rows)} segments")
        parts.append(_details(title, _table(header, rows, "iri"), open_=k == 0))
    return "".join(parts)


def _accuracy_section(p: Page) -> str:
    parts = ['<h2 id="accuracy">Accuracy</h2>\n']
    scored = {n: m for n, m in p.accuracy.items() if "diverged" not in m}
    if p.reference_label and scored:
        bands = list(dict.fromkeys(b for m in scored.values() for b in (m.get("band_db") or {})))
        header = ["estimator", "RMS error (mm)", "correlation (-)",
                  *[f"{b} energy (dB)" for b in bands], "plate errors (mm)"]
        rows = [[n, mm(m.get("rms_mm")), corr(m.get("corr")),
                 *[db((m.get("band_db") or {}).get(b)) for b in bands],
                 " ".join(mm(v) for v in m.get("plates_err_mm") or []) or "–"]
                for n, m in scored.items()]
        rows += [[n, f"diverged: {m['diverged']}", *["–"] * (len(header) - 2)]
                 for n, m in p.accuracy.items() if "diverged" in m]
        parts.append(f"<p>Against the {p.reference_label}: the error after a zero-phase "
                     "band-pass to 0.5-50 m wavelengths, the waveband energy of the estimate "
                     "over the reference's, the plate heights read at the 250 mm moving average "
                     "(docs/accuracy.md).</p>\n")
        parts.append(_table(header, rows, "metrics"))
        wheel_rows = [[n, wheel, mm(v.get("rms_mm")), corr(v.get("corr")),
                       *[db((v.get("band_db") or {}).get(b)) for b in bands],
                       " ".join(mm(x) for x in v.get("plates_err_mm") or []) or "–"]
                      for n, m in scored.items()
                      for wheel, v in (m.get("per_wheel") or {}).items()]
        if wheel_rows:
            parts.append(_details("Per wheel", _table(
                ["estimator", "wheel", *header[1:]], wheel_rows, "per-wheel")))
    elif not p.reference_label:
        parts.append("<p>No reference profile and no simulated truth: accuracy is only the "
                     "truth-free sensor gap below.</p>\n")
    if p.gaps:
        parts.append("<h3>Sensor gap (truth-free)</h3>\n<p>The vehicle model (the estimator's "
                     "own parameters) driven over the estimated road predicts every sensor "
                     "channel; the gap is measured minus predicted. Score: the median over the "
                     "excited channels of std(gap) / std(measured) (the 2006 paper's check of "
                     "the estimated profile against the vehicle's own sensors). A perfect road "
                     "leaves the sensor noise.</p>\n")
        parts.append(_table(["estimator", "sensor gap (%)", "channels scored"],
                            [[n, percent(g.score),
                              str(sum(c.excited for c in g.channels.values()))]
                             for n, g in p.gaps.items()], "gaps"))
        rows = []
        for n, g in p.gaps.items():
            for ch, c in g.channels.items():
                factor, unit = display_unit(p.gap_units.get(ch, ""))
                rows.append([n, ch, unit, *(general(factor * v) if v is not None else "–"
                                            for v in (c.rms, c.std, c.noise)),
                             percent(c.relative),
                             "yes" if c.excited else "no (not moved by the road)"])
        parts.append(_details("Per channel (each row in the unit it names)", _table(
            ["estimator", "channel", "unit", "RMS gap", "std gap", "noise sigma",
             "std gap / std measured (%)", "scored"], rows, "gap-channels")))
    return "".join(parts)


_STYLE = """*{box-sizing:border-box}body{font-family:system-ui,sans-serif;max-width:1250px;
margin:0 auto;padding:.5em 1em;color:#222;line-height:1.4}h1{font-size:1.5em;margin:.4em 0}
h2{border-bottom:1px solid #ccc;margin-top:1.4em}.lead{font-size:1.05em;margin:.4em 0}
.cards{display:grid;grid-template-columns:repeat(auto-fit,minmax(min(100%,520px),1fr));
gap:.8em}.card{border:1px solid #ccc;border-radius:6px;padding:.2em .8em;min-width:0}
.card h3{margin:.4em 0}.wide{grid-column:1/-1}.scroll{overflow-x:auto;max-width:100%}
table{border-collapse:collapse;
margin:.4em 0}th,td{border:1px solid #bbb;padding:.2em .5em;text-align:left}
th{background:#eee}td{font-variant-numeric:tabular-nums;white-space:nowrap}
figure{margin:1em 0}img{max-width:100%;height:auto;display:block}figcaption{color:#555}
.note{color:#555;font-size:.9em}details{margin:.4em 0}summary{cursor:pointer}
code{overflow-wrap:anywhere}"""


def render(p: Page) -> str:
    """The page as one HTML document (str)."""
    parts = ['<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
             '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
             f"<title>{_e(p.title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
             f"<h1>{_e(p.title)}</h1>\n"]
    if p.description:
        parts.append(f'<p class="description">{_e(p.description)}</p>\n')
    parts += [_summary(p), _figures(p), _iri_section(p), _accuracy_section(p)]
    parts.append("<h2>Input</h2>\n" + _table(["item", "value"], p.inputs, "input"))
    for title, header, rows in p.folded:
        parts.append(_details(title, _table(header, rows)))
    parts.append("<h2>Estimators</h2>\n" + _table(
        ["name", "method", "scheme", "compiled core"], p.estimators, "estimators"))
    parts.append(_details("Versions", _table(["package", "version"],
                                             list(p.versions.items()), "versions")))
    parts.append("</body>\n</html>\n")
    return "".join(parts)
