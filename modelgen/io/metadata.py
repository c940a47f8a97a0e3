"""Metadata of measurement and estimate files: typed values in text headers.

A header line holds ``key: value`` text. Values that are not plain strings (numbers, booleans,
lists, mappings) are written as JSON and read back as the same type, so that what a file says
about itself (a seed, the parameter values, the gains, the noise sigmas) is data, not a string
to be parsed again at each use. A string that reads as JSON (``"12"``) would come back as that
JSON value: strings are written as they are, so only strings that look like numbers change type.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any


def encode_metadata(metadata: Mapping[str, Any]) -> dict[str, str]:
    """Header text of each value: strings as they are, anything else as compact JSON."""
    out: dict[str, str] = {}
    for key, value in metadata.items():
        if value is None:
            continue
        out[str(key)] = value if isinstance(value, str) else json.dumps(
            value, separators=(",", ":"), sort_keys=False, default=_plain)
    return out


def _plain(value: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"metadata value {value!r} is not JSON-serializable")


def decode_metadata(metadata: Mapping[str, str]) -> dict[str, Any]:
    """The typed values of header text: JSON where the text is a JSON number, boolean, list or
    object; the text itself otherwise."""
    out: dict[str, Any] = {}
    for key, text in metadata.items():
        out[key] = text
        stripped = text.strip()
        if stripped[:1] in ("{", "[", "-") or stripped[:1].isdigit() or \
                stripped in ("true", "false", "null"):
            try:
                out[key] = json.loads(stripped)
            except json.JSONDecodeError:
                pass
    return out
