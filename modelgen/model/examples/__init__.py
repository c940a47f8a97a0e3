"""Example vehicle files shipped with the package, built through the user-vehicle path
(``modelgen build``) like any vehicle of a user's: not built-in vehicles.

``tractor_semitrailer.py`` (+ ``.toml``)  a loaded tractor-semitrailer in roll and pitch,
                                           11 DOF (the ``semitrailer-roll`` scenario).
"""

from pathlib import Path

EXAMPLES_DIR = Path(__file__).parent


def example_vehicle(name: str) -> Path:
    """The path of the example vehicle file ``name`` (without ``.py``)."""
    return EXAMPLES_DIR / f"{name}.py"
