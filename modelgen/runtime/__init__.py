"""The compiled core at run time: which extension module holds a vehicle's generated C, and
typed calls into it (observer runs, the linear model, the truth simulator). Imports neither
SymPy nor CasADi for a vehicle that is already built."""
