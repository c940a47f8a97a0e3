"""TOML files (parameter sets, sensor files, channel mappings) read with errors that name them."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

from modelgen.errors import SpecError


def read_toml(path: str | os.PathLike[str], what: str) -> dict[str, Any]:
    """The document of a TOML file; ``what`` names the kind of file in the error.

    Raises
    ------
    SpecError
        ``<path>: <what> not found`` or ``<path>: not valid TOML: <parser message>``.
    """
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, IsADirectoryError):
        raise SpecError(f"{path}: {what} not found") from None
    except UnicodeDecodeError as exc:
        raise SpecError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start})"
                        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
