"""Diagnostics: what the reader says about a document (a rule code, a JSON pointer and the rule
registry's words), and the one number and reference validation every part of the reader uses."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..errors import AssetError, plural
from ..file.document import _show, as_int, is_int, is_number


@dataclass(frozen=True)
class Diagnostic:
    """One problem of the document: a rule code, where (JSON pointer), and what."""

    code: str
    pointer: str
    message: str
    fatal: bool = True  # the numbers cannot be computed as the file means them

    def error(self, file: str | None = None) -> AssetError:
        return AssetError(self.message, self.pointer, file)


def diagnostic(code: str, pointer: str, fatal: bool = True, **fields: Any) -> Diagnostic:
    """A diagnostic whose message is the rule registry's template (one text everywhere)."""
    from ..rules import BY_CODE  # imported only when a file is broken

    return Diagnostic(code, pointer, BY_CODE[code].message.format(**fields), fatal)


def detail(pointer: str, message: str, code: str = "SK002") -> Diagnostic:
    return diagnostic(code, pointer, detail=message)


# ------------------------------------------------------------------ one number validation
def finite_float(x: Any) -> float | None:
    """A JSON number as a finite float, else None (bools, NaN, ±inf, 400-digit integers)."""
    if type(x) is float:
        return x if math.isfinite(x) else None
    if is_int(x):
        try:
            return float(x)
        except OverflowError:  # a 400-digit integer: no float holds it
            return None
    return None


def numbers(
    obj: dict, key: str, ptr: str, width: int
) -> tuple[list[float] | None, Diagnostic | None]:
    """A fixed-length array of finite numbers (``translation``, ``matrix``...), or why not."""
    v = obj[key]
    if not isinstance(v, list) or len(v) != width or not all(is_number(x) for x in v):
        return None, diagnostic(
            "SK102", f"{ptr}/{key}", expected=f"an array of {width} numbers", got=_show(v)
        )
    out = []
    for k, x in enumerate(v):
        f = finite_float(x)
        if f is None:
            return None, diagnostic("SK201", f"{ptr}/{key}", k=k, value=_show(x))
        out.append(f)
    return out, None


SINGULAR = {"meshes": "mesh"}


def reference(v: Any, ptr: str, count: int, what: str) -> tuple[int | None, Diagnostic | None]:
    """An index into the ``what`` array (``count`` long): (index, None) or (None, why not)."""
    if type(v) is int and 0 <= v < count:  # the common case, without the general checks
        return v, None
    i = as_int(v)
    if i is None:
        return None, diagnostic("SK102", ptr, expected=f"an index into {what}", got=_show(v))
    if not 0 <= i < count:
        shown = i if abs(i) < 10**30 else _show(v)
        return None, diagnostic(
            "SK101", ptr, what=what, value=shown, count=plural(count, SINGULAR.get(what, what[:-1]))
        )
    return i, None
