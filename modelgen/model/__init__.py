"""The vehicle model layer: what a vehicle is, independent of any observer or sensor.

A vehicle is a file (``NAME``, ``COORDINATES``, ``INPUTS``, ``PARAMETERS``, ``define()``) and a
parameter set (TOML, each value with its unit and source). :mod:`~modelgen.model.mechanics`
derives its equations from the Lagrangian, :mod:`~modelgen.model.parameters` reads parameter
files, :mod:`~modelgen.model.library` finds vehicle files (built-in or a user's path) and
:mod:`~modelgen.model.vehicle` holds the metadata and the numeric model. Imports nothing of
modelgen above :mod:`modelgen.errors`, :mod:`modelgen.io` and :mod:`modelgen.metrics`.
"""
