"""A tiny TOML writer for the fuzzer: the value types TOML has, back to text that tomllib reads.

Tables at the top level become ``[name]`` sections and lists of tables ``[[name]]`` sections
(as the shipped files are written); anything deeper is written inline (``{a = 1, b = [2]}``).
Floats keep NaN and ±inf (``nan``, ``inf``, ``-inf``); keys that are not bare are quoted.
``tests/fuzz/test_fuzz_toml_writer.py`` checks that ``tomllib.loads(dumps(doc)) == doc``.
"""

from __future__ import annotations

import math
import re
from typing import Any

_BARE = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {
    '"': '\\"',
    "\\": "\\\\",
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def key(name: str) -> str:
    """A bare key if it may be one, else a quoted key."""
    return name if _BARE.fullmatch(name) else string(name)


def value(v: Any) -> str:
    """One TOML value, inline."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        text = repr(v)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(v, str):
        return string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{key(k)} = {value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"TOML has no type for {type(v).__name__}: {v!r}")


def _is_table_list(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def dumps(doc: dict[str, Any]) -> str:
    """The document ``doc`` as TOML text (top-level tables as sections)."""
    head, sections = [], []
    for k, v in doc.items():
        if isinstance(v, dict):
            body = "".join(f"{key(kk)} = {value(vv)}\n" for kk, vv in v.items())
            sections.append(f"[{key(k)}]\n{body}")
        elif _is_table_list(v):
            for item in v:
                body = "".join(f"{key(kk)} = {value(vv)}\n" for kk, vv in item.items())
                sections.append(f"[[{key(k)}]]\n{body}")
        else:
            head.append(f"{key(k)} = {value(v)}\n")
    return "".join(head) + "\n".join(sections)
