"""JSON bodies encoded with orjson, once, where the work is done (in the solve worker).

The stdlib encoder took ~0.3 ms of a 20-point solve's ~20 KB answer and the pool then
pickled the dict across processes; the workers now hand the event loop finished bytes.
orjson writes a non-finite float as ``null``: the solver never lets one reach a result
(:func:`solver.export.json.curve_to_json` checks the measured values and raises).
"""

from __future__ import annotations

from typing import Any

import orjson
from starlette.responses import Response


def dumps(obj: Any) -> bytes:
    """Encode ``obj`` (dicts, lists, str, int, float, bool, None, numpy arrays) as JSON."""
    return orjson.dumps(obj, option=orjson.OPT_SERIALIZE_NUMPY)


class EncodedJSON(Response):
    """An ``application/json`` response whose body is already encoded."""

    media_type = "application/json"
