"""`skelcli fk`: the click command over the library."""

from __future__ import annotations

import click

from ..clikit import (
    CONTEXT,
    index_or_name,
    open_asset,
    output_format,
    outside_option,
    parse_times,
    scene_option,
    selection,
    skin_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("model", required=False, type=click.Path(dir_okay=False))
@click.option(
    "--pose",
    "pose_path",
    metavar="POSE",
    type=click.Path(dir_okay=False),
    help="Pose JSON file (its 'model' is used when MODEL is omitted).",
)
@skin_option
@scene_option
@click.option("--animation", "-a", metavar="A", help="Animation index or name.")
@click.option(
    "--time",
    "-t",
    "times",
    multiple=True,
    metavar="T",
    help="Time in seconds; repeatable or a comma list.",
)
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True, max=1e6),
    metavar="F",
    help="Sample the whole clip every 1/F s, both ends included.",
)
@click.option("--relative-to", metavar="NODE", help="Output ᴺᴼᴰᴱTₙ = world(NODE)⁻¹·world(n).")
@click.option("--skinning", is_flag=True, help="Output world(j)·IBM(j) in skin joint order.")
@click.option(
    "--format",
    "-f",
    "fmt",
    type=click.Choice(["table", "json", "csv", "npy"]),
    default=None,
    help="Output format  [default: from the -o extension (.npy, .json, .csv), else table]",
)
@click.option(
    "--decompose",
    is_flag=True,
    help="Translation, quaternion, Euler angles and scale instead of matrices.",
)
@click.option(
    "--euler-order",
    type=click.Choice(["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]),
    default="XYZ",
    show_default=True,
    help="With --decompose: R = R[0]·R[1]·R[2] (as in pose files).",
)
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout).")
@outside_option
def fk(
    model,
    pose_path,
    skin,
    scene,
    animation,
    times,
    fps,
    relative_to,
    skinning,
    fmt,
    decompose,
    euler_order,
    output,
    allow_outside,
):
    """Forward kinematics: the world matrix of every node of one hierarchy.

    Default hierarchy: skin 0 (the scene for a file without skins). Without
    --animation the rest pose is used. Matrices are row-major, translation in
    the last column.

    \b
    Examples:
      skelcli fk Fox.gltf
      skelcli fk Fox.gltf --animation Walk --time 0.25,0.5 --format json
      skelcli fk Fox.gltf -a Run --fps 30 --format npy -o run.npy
      skelcli fk Fox.gltf --relative-to b_Hip_01 --format csv
      skelcli fk --pose pose.json --skinning
      skelcli fk Fox.gltf --decompose --euler-order ZYX
    """
    from ..commands.fk.render import fk_npy, fk_text
    from ..commands.fk.report import fk_report
    from ..output.atomic import atomic_output

    if skinning and (scene or relative_to):
        raise click.UsageError("--skinning works on a skin, without --relative-to")
    fmt = output_format(fmt, output)
    if decompose and fmt == "npy":
        raise click.UsageError("--decompose writes table, json or csv (npy holds matrices)")
    model, pose, skin = selection(model, pose_path, skin, scene, animation, times, fps)
    asset = open_asset(model, allow_outside)
    report = fk_report(
        asset,
        skin=skin,
        scene=scene,
        animation=index_or_name(animation),
        times=parse_times(times) if times else None,
        fps=fps,
        pose=pose,
        relative_to=relative_to,
        skinning=skinning,
        binary=fmt == "npy",
    )
    protect = (model, pose_path or "", *map(str, asset.input_files))
    with atomic_output(output, binary=fmt == "npy", protect=protect) as out:
        fk_npy(out, report) if fmt == "npy" else fk_text(
            out, report, fmt, euler_order if decompose else None
        )
