"""The NumPy oracle of the observers: the arithmetic every generated C function must reproduce.

One module per method (:mod:`~modelgen.observers.oracle.smo1`,
:mod:`~modelgen.observers.oracle.sta`, :mod:`~modelgen.observers.oracle.hosm`,
:mod:`~modelgen.observers.oracle.hosm_model`) holds its
equations (``explicit`` and ``implicit``); :func:`~modelgen.observers.oracle.step.step` is the
scaffolding they share (unpacking, tyre inversion, outputs) and
:func:`~modelgen.observers.oracle.run.run_oracle` loops it over a measurement array. Imports
neither CasADi nor (until model matrices are first needed) SymPy. The equations are in
docs/observers.md.
"""

from __future__ import annotations

from modelgen.observers.oracle.common import Outputs
from modelgen.observers.oracle.run import run_oracle
from modelgen.observers.oracle.step import MODULES, step

__all__ = ["MODULES", "Outputs", "run_oracle", "step"]
