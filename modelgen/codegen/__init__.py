"""Code generation: SymPy models -> CasADi step functions -> C, and the build of a vehicle.

The only layer that imports CasADi. It turns a vehicle (:mod:`modelgen.model`) and the observer
catalog (:mod:`modelgen.observers`) into C sources (:mod:`~modelgen.codegen.render`), writes or
checks the committed ``generated/`` tree (:mod:`~modelgen.codegen.tree`), and compiles a vehicle
into a loadable core. Nothing on the runtime path imports it for a built-in vehicle.
"""
