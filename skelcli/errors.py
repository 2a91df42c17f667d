"""Error types. Every failure a user can cause ends up as one of these."""

from __future__ import annotations


class SkelcliError(Exception):
    """Base class; ``str()`` is the one-line message printed after ``skelcli: error:``."""


class AssetError(SkelcliError):
    """The asset (or a file it references) is unreadable or invalid.

    ``pointer`` is an RFC 6901 JSON pointer into the glTF JSON ("" for the file itself).
    """

    def __init__(self, message: str, pointer: str = "", file: str | None = None):
        super().__init__(message)
        self.message = message
        self.pointer = pointer
        self.file = file

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.pointer) if p]
        return ": ".join([*parts, self.message])


class UsageError(SkelcliError):
    """A request that does not fit the asset (unknown skin, joint, animation...)."""


def pointer(*parts: object) -> str:
    """Build an RFC 6901 pointer from path parts, escaping ``~`` and ``/``."""
    out = []
    for p in parts:
        s = str(p).replace("~", "~0").replace("/", "~1")
        out.append("/" + s)
    return "".join(out)


_UNSAFE = {c: f"\\x{c:02x}" for c in [*range(0x20), *range(0x7F, 0xA0)]}
_UNSAFE.update({c: f"\\u{c:04x}" for c in [*range(0x202A, 0x202F), *range(0x2066, 0x206A)]})


def printable(s: str) -> str:
    """``s`` with control characters (newlines, terminal escapes, bidi overrides) escaped,
    so text from a file can never break a line or drive the terminal."""
    return s.translate(_UNSAFE)


def plural(n: int, word: str, words: str | None = None) -> str:
    """``n`` and the noun agreeing with it: "1 skin", "0 skins", "2 matrices" (with ``words``)."""
    return f"{n} {word if n == 1 else words or word + 's'}"


def closest(name: str, candidates: list[str], n: int = 3) -> str:
    """A ' (did you mean ...?)' hint, or ''."""
    import difflib

    hits = difflib.get_close_matches(name, [c for c in candidates if c], n=n, cutoff=0.5)
    return f" (did you mean {', '.join(repr(h) for h in hits)}?)" if hits else ""
