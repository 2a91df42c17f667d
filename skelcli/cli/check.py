"""`skelcli check / rules`: the click commands over the library."""

from __future__ import annotations

import sys

import click

from ..clikit import (
    CONTEXT,
    colour,
    map_option,
    outside_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("paths", nargs=-1, required=True, metavar="PATH...")
@click.option(
    "--format",
    "-f",
    "fmt",
    default="text",
    show_default=True,
    type=click.Choice(["text", "json", "github", "junit", "sarif", "gitlab", "html"]),
)
@click.option(
    "--statistics", is_flag=True, help="Counts per rule instead of the findings (text or json)."
)
@click.option(
    "--select",
    multiple=True,
    metavar="CODES",
    help="Only these rules (codes, prefixes: SK1,SK305).",
)
@click.option("--ignore", multiple=True, metavar="CODES", help="Skip these rules.")
@click.option(
    "--fail-on",
    type=click.Choice(["error", "warning", "info"]),
    default=None,
    help="Exit 1 on findings at or above this severity  [default: error]",
)
@click.option(
    "--quiet",
    "-q",
    is_flag=True,
    help="Warnings and errors only: the default, unless the configuration's min-severity says info.",
)
@click.option(
    "--min-severity",
    type=click.Choice(["info", "warning", "error"]),
    default=None,
    help="Report only findings at or above this severity; infos are what a clean export "
    "may well carry  [default: warning; info with --fail-on info]",
)
@click.option(
    "--tolerance",
    type=float,
    default=None,
    metavar="EPS",
    help="One threshold for every rule  [default: each rule its own, see skelcli rules]",
)
@click.option(
    "--jobs",
    "-j",
    type=click.IntRange(min=1),
    default=None,
    metavar="N",
    help="Parallel processes  [default: one per CPU for many files]",
)
@click.option(
    "--shard", "shard_spec", metavar="K/N", help="Check only the K-th of N slices of the files."
)
@click.option(
    "--config",
    type=click.Path(dir_okay=False),
    metavar="FILE",
    help="Config file  [default: nearest pyproject.toml with [tool.skelcli]]",
)
@click.option(
    "--humanoid",
    is_flag=True,
    help="Humanoid rules (SK7xx) on rigs without a map too (automatic map).",
)
@map_option
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout).")
@click.option(
    "--cache-dir",
    metavar="DIR",
    help="Result cache folder  [default: $SKELCLI_CACHE_DIR, else ./.skelcli_cache]",
)
@click.option("--no-cache", is_flag=True, help="Neither read nor write the result cache.")
@outside_option
def check(
    paths,
    fmt,
    statistics,
    select,
    ignore,
    fail_on,
    quiet,
    min_severity,
    tolerance,
    jobs,
    shard_spec,
    config,
    humanoid,
    map_file,
    output,
    cache_dir,
    no_cache,
    allow_outside,
):
    """Lint glTF assets: frames, skins, animations, skin weights (asset CI).

    PATH: files, directories (searched for *.gltf / *.glb / *.vrm / *.vrma) or glob patterns.
    Exit codes: 0 clean, 1 findings at or above --fail-on, 2 usage errors.

    \b
    Examples:
      skelcli check assets/
      skelcli check assets/ --quiet           warnings and errors only
      skelcli check "assets/**/*.glb" --format sarif -o skelcli.sarif
      skelcli check assets/ --select SK2 --fail-on warning --jobs 4 --shard 1/4
      skelcli check assets/ --statistics
      skelcli check assets/ --format html -o report.html
      skelcli check rig.glb --humanoid --map rig-map.json
    """
    from ..commands.check.command import run_check

    if quiet and min_severity:
        raise click.UsageError("--quiet is --min-severity warning: give one of them")
    code = run_check(
        paths=paths,
        fmt=fmt,
        select=select,
        ignore=ignore,
        fail_on=fail_on,
        tolerance=tolerance,
        jobs=jobs,
        shard_spec=shard_spec,
        config=config,
        output=output,
        allow_outside=allow_outside,
        statistics=statistics,
        humanoid=humanoid,
        map_file=map_file,
        cache_dir=cache_dir,
        no_cache=no_cache,
        min_severity="warning" if quiet else min_severity,
        colour=colour(sys.stdout),
    )
    click.get_current_context().exit(code)


@click.command(context_settings=CONTEXT)
@click.option(
    "--format",
    "-f",
    "fmt",
    type=click.Choice(["text", "markdown", "json"]),
    default="text",
    show_default=True,
)
def rules(fmt):
    """List the rules of `skelcli check` (markdown: the table of docs/rules.md)."""
    from ..commands.check.command import run_rules

    run_rules(fmt, sys.stdout)
