"""numpy's floating-point warnings switched off, cheaply where they are off already.

``with quiet():`` is ``with np.errstate(all="ignore"):`` that remembers (in a context variable,
so threads and tasks keep their own) that the warnings are off: nested inside another one it
costs a lookup instead of numpy's state switch (microseconds, on each of the dozens of arrays a
file decodes). A region that turns a warning back on inside must use ``np.errstate`` itself.
"""

from __future__ import annotations

import contextvars
import typing

import numpy as np

_OFF: contextvars.ContextVar[bool] = contextvars.ContextVar("skelcli_fp_off", default=False)


class quiet:
    """Context manager: floating-point warnings (divide, overflow, underflow, invalid) ignored."""

    __slots__ = ("_state", "_token")

    def __enter__(self) -> quiet:
        if _OFF.get():
            self._state = None
        else:
            self._state = np.errstate(all="ignore")
            self._state.__enter__()
            self._token = _OFF.set(True)
        return self

    def __exit__(self, *exc) -> typing.Literal[False]:
        if self._state is not None:
            _OFF.reset(self._token)
            self._state.__exit__(*exc)
        return False
