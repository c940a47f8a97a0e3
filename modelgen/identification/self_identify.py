"""The parameters a drive itself identifies, for the estimate of that same drive.

A vehicle in service is not its data sheet: dampers wear, springs sag. What the drive's
road-free equations hold (the suspension's springs and dampers, the body's inertias, the
anti-roll bars) is identifiable on the drive's own unknown road
(:func:`~modelgen.identification.identify.identify_drives`, its automatic band); the body mass
of the start set is the scale, and the tyres, wheels and body mass keep their sheet values.
``modelgen estimate --self-identify`` and ``modelgen batch --self-identify`` estimate with the
result and record it in the estimate's header (``self_identified``).
"""

from __future__ import annotations

from typing import Any

from modelgen.identification.identify import identify_drives
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel


def self_identified(measurement: Any, model: VehicleModel, start: ParameterSet
                    ) -> tuple[ParameterSet, dict[str, Any]]:
    """The start set with the values identified on ``measurement`` itself (no bootstrap),
    and the record the estimate's header keeps: ``method`` (with the band), ``validation``
    (share of the rows' force explained on held-back data), ``start`` (the set's name),
    ``values`` (name -> SI value of every identified parameter) and ``not_identifiable``.

    Raises
    ------
    DataError
        A drive shorter than the fit needs (25 s: five 5 s blocks).
    SpecError
        Sensors that identify nothing.
    """
    res = identify_drives([measurement], model, start, bootstrap=0)
    record = {"method": res.method, "validation": res.validation, "start": start.name,
              "values": {n: res.params.values[n] for n in res.free},
              "not_identifiable": sorted(res.not_identifiable)}
    return res.params, record
