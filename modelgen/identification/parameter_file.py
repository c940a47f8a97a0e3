"""An identified parameter set as a parameter TOML in the usual schema.

Each value keeps its unit and carries a ``source``; identified values add ``ci95 = [low, high]``
(SI units). An ``[identification]`` table records the method, the drives, the validation score
(and the start values' on the same data), what was not identifiable, what the data cannot
determine, and ``accepted_despite`` when ``--accept`` kept a result that
:func:`~modelgen.identification.identify.refusals` refused. The file loads like any set
(``--params IDENTIFIED.toml``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from modelgen.identification.identify import Identified
from modelgen.io.atomic import atomic_open
from modelgen.model.vehicle import VehicleModel


def _string(text: str) -> str:
    return json.dumps(text, ensure_ascii=False)  # a TOML basic string


def _number(value: float) -> str:
    return repr(float(value))


def parameter_toml(result: Identified, model: VehicleModel) -> str:
    """The file's text."""
    lines = [f"vehicle = {_string(model.name)}",
             f"description = {_string('identified by modelgen identify: ' + result.method)}",
             "", "[identification]", f"method = {_string(result.method)}",
             f"drives = [{', '.join(_string(s) for s in result.sources)}]",
             f"validation = {_number(result.validation)}"]
    if np.isfinite(result.start_validation):
        lines.append(f"start_validation = {_number(result.start_validation)}")
    lines.append(f"identified = [{', '.join(_string(n) for n in result.free)}]")
    if result.accepted:
        # kept with --accept although refused: whoever loads the file should know why
        lines.append(f"accepted_despite = {_string(result.accepted)}")
    if result.undetermined:
        lines.append("[identification.undetermined]")
        lines += [f"{n} = {_string(why)}" for n, why in result.undetermined.items()]
    if result.not_identifiable:
        lines.append("[identification.not_identifiable]")
        lines += [f"{n} = {_string(why)}" for n, why in result.not_identifiable.items()]
    lines += ["", "[parameters]"]
    for p in model.parameters:
        entry = [f"value = {_number(result.params.values[p.name])}", f"unit = {_string(p.unit)}",
                 f"source = {_string(result.params.sources[p.name])}"]
        if p.name in result.ci95:
            lo, hi = result.ci95[p.name]
            entry.append(f"ci95 = [{_number(lo)}, {_number(hi)}]")
        lines.append(f"{p.name} = {{ {', '.join(entry)} }}")
    return "\n".join(lines) + "\n"


def write_parameter_toml(path: str | os.PathLike[str], result: Identified, model: VehicleModel,
                         force: bool = False) -> Path:
    """Write atomically (an existing file is kept unless ``force``)."""
    with atomic_open(path, "w", force=force) as handle:
        handle.write(parameter_toml(result, model))
    return Path(path)
