"""Renderers over one list of findings (ruff's formats): each format a module, imported only
when it is asked for, so `skelcli check` of one file pays for no format it does not print.

``text`` (text, json, --statistics), ``ci`` (github, junit, gitlab), ``sarif``, ``html``
(pictures and tables); ``results`` holds what they all render.

May import: ``check.findings`` and ``check.locate``, ``skelcli.rules``; ``html`` also
``commands.render``. Never the reader or a rule family.
"""

from __future__ import annotations

import importlib
from typing import IO

from .results import FileResult, failing, shown, summary

FORMATS = ("text", "json", "github", "junit", "sarif", "gitlab", "html")
STATISTICS_FORMATS = ("text", "json")
# format -> (module, function): the registry of renderers
RENDERERS = {
    "text": ("text", "render_text"),
    "json": ("text", "render_json"),
    "github": ("ci", "render_github"),
    "junit": ("ci", "render_junit"),
    "sarif": ("sarif", "render_sarif"),
    "gitlab": ("ci", "render_gitlab"),
    "html": ("html", "render_html"),
}


def render(
    fmt: str, results: list[FileResult], out: IO[str], fail_on: str = "error", colour: bool = False
) -> None:
    module, name = RENDERERS[fmt]
    fn = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    fn(results, out, fail_on, colour)


def statistics(results: list[FileResult]) -> list[dict]:
    from .text import statistics as count

    return count(results)


def render_statistics(fmt: str, results: list[FileResult], out: IO[str]) -> None:
    from .text import render_statistics as show

    show(fmt, results, out)


__all__ = [
    "FORMATS",
    "RENDERERS",
    "STATISTICS_FORMATS",
    "FileResult",
    "failing",
    "render",
    "render_statistics",
    "shown",
    "statistics",
    "summary",
]
