"""The built-in vehicle files, written exactly as a user writes one (docs/vehicles.md), and
their parameter sets under ``params/<vehicle>/``."""
