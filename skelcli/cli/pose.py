"""`skelcli pose`: the click command over the library."""

from __future__ import annotations

import click

from ..clikit import (
    CONTEXT,
    index_or_name,
    outside_option,
    posed,
    skin_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("model", required=False, type=click.Path(dir_okay=False))
@skin_option
@click.option(
    "--pose", "pose_path", metavar="POSE", type=click.Path(dir_okay=False), help="Pose JSON file."
)
@click.option("--animation", "-a", metavar="A", help="Animation index or name.")
@click.option(
    "--time",
    "-t",
    "time",
    type=float,
    metavar="T",
    help="Time in seconds (default: the first key).",
)
@click.option("--skeleton", is_flag=True, help="Add the bones as thin boxes.")
@click.option(
    "-o",
    "--output",
    required=True,
    metavar="OUT",
    help="OUT.glb, .gltf, .obj, .ply or .stl (the format follows the extension).",
)
@outside_option
def pose(model, skin, pose_path, animation, time, skeleton, output, allow_outside):
    """Pose the meshes (linear blend skinning) and export them with trimesh.

    Needs the optional extra: pip install 'skelcli[mesh]'. The skinned mesh node's own
    transform is ignored (as the glTF spec says); other meshes follow their node.

    \b
    Examples:
      skelcli pose Fox.gltf -a Run --time 0.5 -o fox-run.glb
      skelcli pose --pose pose.json --skeleton -o posed.obj
    """
    from ..commands.pose import run_pose

    if time is not None and animation is None:
        raise click.UsageError("--time needs --animation")
    p = posed(
        model,
        pose_path,
        skin,
        False,
        animation,
        (repr(time),) if time is not None else (),
        None,
        allow_outside,
    )
    if p.pose and len(p.pose) > 1:
        raise click.UsageError("pose exports one pose: the pose file holds a list")
    run_pose(
        p.asset,
        clip=p.clip,
        time=p.times[0] if p.times else None,
        pose=p.pose,
        skeleton=skeleton,
        output=output,
        protect=p.protect,
        skin=index_or_name(skin),
    )
