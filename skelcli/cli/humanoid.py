"""`skelcli humanoid`: the click command over the library."""

from __future__ import annotations

import sys

import click

from ..clikit import (
    CONTEXT,
    each,
    index_or_name,
    map_option,
    model_files,
    models_argument,
    open_asset,
    outside_option,
    per_model_outputs,
    skin_option,
)


@click.command(context_settings=CONTEXT)
@models_argument()
@skin_option
@map_option
@click.option("--auto", is_flag=True, help="An automatic map even where the file has its own.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON (what --map reads).")
@click.option(
    "-o",
    "--output",
    default="-",
    metavar="OUT",
    help="Output file ('-': stdout), JSON; with several models a folder: OUT/<name>.json each.",
)
@outside_option
def humanoid(models, skin, map_file, auto, as_json, output, allow_outside):
    """Which node is each VRM humanoid bone: the file's map (VRM 1.0, VRM 0.x, VRMA), else automatic.

    MODEL...: files, folders or glob patterns. Several print one table per file (--json: a
    list); -o DIR writes each model's map as DIR/<name>.json (what --map reads).

    \b
    Examples:
      skelcli humanoid avatar.vrm
      skelcli humanoid rig.glb --json -o rig-map.json
      skelcli humanoid rig.glb --map fixed-map.json
      skelcli humanoid rigs/ -o maps/
    """
    from ..commands.humanoid import humanoid_json, humanoid_report, humanoid_table
    from ..output.atomic import atomic_output
    from ..output.report import wrote

    files, several = model_files(models)
    protect_map = tuple(p for p in (map_file,) if p)
    if not several:
        model = files[0]
        asset = open_asset(model, allow_outside)
        report = humanoid_report(
            asset, model, skin=index_or_name(skin), map_file=map_file, auto=auto
        )
        with atomic_output(output, protect=(model, *protect_map)) as out:
            out.write(humanoid_json(report) if as_json or output != "-" else humanoid_table(report))
        if output != "-":
            wrote(output)
        if report.not_humanoid:  # a quadruped named like a humanoid: said, and exit 1
            sys.exit(1)
        return
    targets = per_model_outputs(files, output, ".json", "skelcli humanoid")
    if output != "-" and targets is None:
        raise click.UsageError(
            f"-o {output}: several models write one map each: give an existing folder"
        )

    texts: list[str] = []
    not_humanoid: list[str] = []

    def one(model: str) -> None:
        asset = open_asset(model, allow_outside)
        report = humanoid_report(
            asset, model, skin=index_or_name(skin), map_file=map_file, auto=auto
        )
        if report.not_humanoid:
            not_humanoid.append(model)
        if targets is not None:
            with atomic_output(targets[model], protect=(*files, *protect_map)) as out:
                out.write(humanoid_json(report))
            wrote(targets[model])
        else:
            texts.append(humanoid_json(report).rstrip() if as_json else humanoid_table(report))

    code = each(files, one)
    if targets is None:
        with atomic_output("-") as out:
            out.write("[" + ",\n".join(texts) + "]\n" if as_json else "\n".join(texts))
    click.get_current_context().exit(code or (1 if not_humanoid else 0))
