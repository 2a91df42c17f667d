"""Where JSON values sit in a document's text, by JSON pointer: one regex token pass, shared by
`check`'s source positions (SARIF regions, GitHub/GitLab lines) and `fix`'s byte-exact edits."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator

TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|[{}\[\],:]|[^\s{}\[\],:"]+', re.S)


def _key(tok: str) -> str:
    """An object key token as a pointer segment (RFC 6901 escapes)."""
    if "\\" not in tok:  # no escape: the text between the quotes is the key
        key = tok[1:-1]
    else:
        try:
            key = json.loads(tok)
        except ValueError:
            key = tok[1:-1]
    return key.replace("~", "~0").replace("/", "~1")


def walk(text: str) -> Iterator[tuple[str, int, int, int | None]]:
    """(pointer, start, end, key start or None) of every value in document order: scalars once,
    objects and arrays twice — at their opening bracket (``end`` just after it) and at their
    closing one (``end`` after the whole value)."""
    stack: list[list] = []  # [kind, path, key-or-index, expecting_key, key_start]
    opened: list[tuple[str, int, int | None]] = []  # (pointer, start, key start) of open containers
    for m in TOKEN.finditer(text):
        tok = m.group()
        if not stack:
            if tok in "{[":
                stack.append([tok, "", 0 if tok == "[" else None, tok == "{", None])
                opened.append(("", m.start(), None))
                yield "", m.start(), m.end(), None
            continue
        top = stack[-1]
        if tok in "}]":
            stack.pop()
            ptr, start, key_start = opened.pop()
            yield ptr, start, m.end(), key_start
            continue
        if tok == ",":
            if top[0] == "[":
                top[2] += 1
            else:
                top[3] = True
            continue
        if tok == ":":
            continue
        if top[0] == "{" and top[3]:
            top[2], top[3], top[4] = _key(tok), False, m.start()
            continue
        path = f"{top[1]}/{top[2]}"
        key_start = top[4] if top[0] == "{" else None
        yield path, m.start(), m.end(), key_start
        if tok in "{[":
            stack.append([tok, path, 0 if tok == "[" else None, tok == "{", None])
            opened.append((path, m.start(), key_start))


def spans(text: str) -> dict[str, tuple[int, int, int | None]]:
    """{pointer: (value start, value end, key start or None)} for every value."""
    return {
        ptr: (start, end, key) for ptr, start, end, key in walk(text)
    }  # a container's close wins
