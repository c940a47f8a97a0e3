"""Fleet scale: many drives in one batch (``modelgen batch``), locally or on a Dask cluster.

:mod:`~modelgen.fleet.inputs` finds the drives and hashes them, :mod:`~modelgen.fleet.config`
fixes what is computed, :mod:`~modelgen.fleet.stream` reads a CSV drive in chunks and runs an
observer over them in bounded memory, :mod:`~modelgen.fleet.segments` computes the road
metrics per segment, :mod:`~modelgen.fleet.drive` processes one drive (isolated: a failure is a
row, not an exception), :mod:`~modelgen.fleet.batch` schedules the drives and keeps the
manifest that makes a batch resumable, :mod:`~modelgen.fleet.summary` writes the table.
"""
