"""The bodies of ``skelcli check`` and ``skelcli rules`` (the CLI stays declarative)."""

from __future__ import annotations

import json

from ...errors import OptionError
from ...rules import RULES, markdown_table, resolve_ignores, resolve_selectors, text_table
from .config import load_settings, severity
from .formats import STATISTICS_FORMATS, failing, render, render_statistics, shown
from .runner import check_files, collect, parse_shard, shard


def run_check(
    *,
    paths,
    fmt,
    select,
    ignore,
    fail_on,
    tolerance,
    jobs,
    shard_spec,
    config,
    output,
    allow_outside,
    statistics: bool = False,
    humanoid: bool = False,
    map_file: str | None = None,
    cache_dir: str | None = None,
    no_cache: bool = False,
    min_severity: str | None = None,
    colour: bool = False,
) -> int:
    """Check the files; returns the exit code (0 clean, 1 findings at or above fail-on).

    Findings below ``min_severity`` (else the configuration's) are left out of every format and
    of the exit code; the summary says how many. ``colour``: ANSI colours in the text format.
    With ``statistics`` the counts per rule are printed instead of the findings (same exit code).
    Results are cached (``cache_dir``, else $SKELCLI_CACHE_DIR, else ./.skelcli_cache) unless
    ``no_cache``."""
    from ...output.atomic import atomic_output
    from ...output.report import wrote

    if statistics and fmt not in STATISTICS_FORMATS:
        raise OptionError(f"--statistics prints text or json, not --format {fmt}")
    s = load_settings(config)
    try:
        if select:
            s.select = resolve_selectors(_split(select), "--select")
        if ignore:
            s.ignore = s.ignore | resolve_ignores(_split(ignore), "--ignore")
        if fail_on:
            s.fail_on = severity(fail_on)
        if min_severity:
            s.min_severity = severity(min_severity)
    except ValueError as e:
        raise OptionError(str(e)) from None
    if tolerance is not None:
        if not 0 < tolerance < 1:
            raise OptionError(f"--tolerance {tolerance}: expected a number in (0, 1)")
        s.tolerance = tolerance
    if humanoid:
        s.humanoid = True
    if map_file is not None:
        s.map_file = map_file
    files = shard(collect(paths), parse_shard(shard_spec))
    cache = None
    if not no_cache and files:
        from .cache import Cache, folder_for
        from .runner import options

        cache = Cache(folder_for(cache_dir), options(s, allow_outside), s)
    results = check_files(files, s, jobs=jobs, allow_outside=allow_outside, cache=cache)
    results = shown(results, s.reported)  # one filter, before any format renders
    colour = colour and fmt == "text" and output == "-"
    with atomic_output(output, protect=tuple(files)) as out:
        if statistics:
            render_statistics(fmt, results, out)
        else:
            render(fmt, results, out, s.fail_on, colour)
    wrote(output)
    return 1 if any(failing(f, s.fail_on) for r in results for f in r.findings) else 0


def _split(values) -> list[str]:
    return [p.strip() for v in values for p in v.split(",") if p.strip()]


def run_rules(fmt: str, out) -> None:
    if fmt == "markdown":
        out.write(markdown_table())
    elif fmt == "json":
        json.dump(
            [
                {
                    "code": r.code,
                    "name": r.name,
                    "severity": r.severity,
                    "threshold": r.threshold or None,
                    "limit": r.limit,
                    "sized": r.sized,
                    "message": r.message,
                    "gltf_validator": r.gltf_validator,
                    "description": r.description,
                    "fix": r.fix,
                }
                for r in RULES
            ],
            out,
            indent=1,
        )
        out.write("\n")
    else:
        out.write(text_table())
