"""`skelcli export`: the click command over the library."""

from __future__ import annotations

import click

from ..clikit import (
    CONTEXT,
    index_or_name,
    open_asset,
    outside_option,
    skin_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("model", type=click.Path(dir_okay=False))
@click.option(
    "--animation",
    "-a",
    metavar="A",
    help="Clip, index or name  [default: the first; none: the rest pose]",
)
@skin_option
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True, max=1e6),
    metavar="F",
    help="Frames per second  [default: 30]",
)
@click.option(
    "--euler",
    type=click.Choice(["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]),
    default="ZXY",
    show_default=True,
    help="Rotation channel order.",
)
@click.option(
    "-o", "--output", required=True, metavar="CLIP.bvh", help="Output file ('-': stdout)."
)
@outside_option
def export(model, animation, skin, fps, euler, output, allow_outside):
    """Write a skeleton and one clip as BVH (HIERARCHY + MOTION).

    \b
    Examples:
      skelcli export Fox.gltf -a Walk -o walk.bvh
      skelcli export avatar.vrm -a dance --fps 60 --euler XYZ -o - | head
    """
    from ..commands.export import export_bvh
    from ..output.atomic import atomic_output

    asset = open_asset(model, allow_outside)
    result = export_bvh(
        asset, animation=index_or_name(animation), skin=index_or_name(skin), fps=fps, euler=euler
    )
    with atomic_output(output, protect=(model, *map(str, asset.input_files))) as out:
        out.write(result.text)
