"""What each sliding-mode observer is, independent of how it is run.

The method catalog (:mod:`~modelgen.observers.methods`), the flat vectors every implementation
exchanges (:mod:`~modelgen.observers.layout`), the run-loop policy shared by the compiled core and
the oracle (:mod:`~modelgen.observers.policy`), the gain rules of the theory
(:mod:`~modelgen.observers.gains`) and the NumPy oracle that defines every observer's arithmetic
(:mod:`~modelgen.observers.oracle`), against which the generated C is checked.
"""
