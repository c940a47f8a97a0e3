"""The parameters a drive itself identifies, for the estimate of that same drive.

A vehicle in service is not its data sheet: dampers wear, springs sag, loads change the body
mass. On a vehicle with two tyres on one track the drive identifies the body mass, the body
inertias, every spring and damper and the tyres, relative to the unsprung
masses of the start set (:mod:`~modelgen.identification.track_consistency`: the rear wheels
roll the road the front wheels rolled). Otherwise (a quarter car, one axle) only what the
road-free equations hold is identifiable on the drive's unknown road: the suspension's
springs and dampers, the body's inertias and the anti-roll bars
(:func:`~modelgen.identification.identify.identify_drives`, its automatic band), with the
body mass of the start set as the scale and the tyres, wheels and body mass at their sheet
values. ``modelgen estimate --self-identify`` and ``modelgen batch --self-identify``
estimate with the result and record it in the estimate's header (``self_identified``).
"""

from __future__ import annotations

from typing import Any

from modelgen.identification.identify import identify_drives
from modelgen.identification.track_consistency import track_identified, track_pairs
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel


def self_identified(measurement: Any, model: VehicleModel, start: ParameterSet
                    ) -> tuple[ParameterSet, dict[str, Any]]:
    """The start set with the values identified on ``measurement`` itself (no bootstrap),
    and the record the estimate's header keeps: ``method`` (with the band), ``validation``
    (share of the rows' force explained on held-back data; for the track fit, the share of
    the road both axles agree on), ``start`` (the set's name),
    ``values`` (name -> SI value of every identified parameter) and ``not_identifiable``.

    Raises
    ------
    DataError
        A drive shorter than the fit needs (25 s: five 5 s blocks).
    SpecError
        Sensors that identify nothing.
    """
    if track_pairs(model, start):
        return track_identified(measurement, model, start)
    res = identify_drives([measurement], model, start, bootstrap=0)
    record = {"method": res.method, "validation": res.validation, "start": start.name,
              "values": {n: res.params.values[n] for n in res.free},
              "not_identifiable": sorted(res.not_identifiable)}
    return res.params, record
