"""CasADi definitions of the observers' step functions (one module per method).

Each module exposes ``build(terms, scheme, blocks, gains, y, dt)`` returning the SX expressions of
one step (:class:`~modelgen.observers.methods.Step`);
:func:`modelgen.codegen.observers.step.step_function` assembles them into
``step(x, y, p, dt) -> (x_next, out)`` with the blocks of the catalog
(:mod:`modelgen.observers.methods`). The equations are those of the NumPy oracle
(:mod:`modelgen.observers.oracle`), which documents them with their sources; these modules restate
them in CasADi, independently written, and the tests hold the two to 1e-12.

Imports CasADi: used to generate code, never on the runtime path.
"""
