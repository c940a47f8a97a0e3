"""Parameter identification: a vehicle's own parameters from its own drives
(docs/identification.md).

The layer above estimation and below analysis; with the code generator, the only one that
imports CasADi (its IPOPT solves the fits).
"""
