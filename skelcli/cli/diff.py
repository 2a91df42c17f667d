"""`skelcli diff`: the click command over the library."""

from __future__ import annotations

import click

from ..clikit import (
    CONTEXT,
    index_or_name,
    outside_option,
    skin_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("a", type=click.Path(dir_okay=False))
@click.argument("b", type=click.Path(dir_okay=False))
@skin_option
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON.")
@click.option(
    "--tolerance",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    metavar="EPS",
    help="Relative tolerance of rest and bind deltas  [default: 1e-4]",
)
@click.option(
    "--humanoid",
    is_flag=True,
    help="Match joints through humanoid maps (automatic where a file has none).",
)
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout).")
@outside_option
def diff(a, b, skin, as_json, tolerance, humanoid, output, allow_outside):
    """Compare two files' skeletons: can clips and skins of A drive B?

    Joints are matched by name (by humanoid bone when both files have a map, or with --humanoid). Verdict: identical (exit 0), same topology with a
    different rest or bind pose, or incompatible (exit 1); errors exit 2.

    \b
    Examples:
      skelcli diff Fox.gltf Fox.gltfpack.glb
      skelcli diff old.glb new.glb --json
    """
    from ..commands.diff import DEFAULT_TOLERANCE, diff_json, diff_report, diff_text
    from ..model.loader import load
    from ..output.atomic import atomic_output

    report = diff_report(
        load(a, allow_outside=allow_outside),
        load(b, allow_outside=allow_outside),
        skin=index_or_name(skin),
        tolerance=tolerance or DEFAULT_TOLERANCE,
        humanoid=humanoid,
    )
    with atomic_output(output, protect=(a, b)) as out:
        out.write(diff_json(report) if as_json else diff_text(report))
    click.get_current_context().exit(0 if report.verdict == "identical" else 1)
