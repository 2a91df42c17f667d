"""`skelcli retarget`: the click command over the library."""

from __future__ import annotations

import sys

import click

from ..clikit import (
    CONTEXT,
    outside_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("source", type=click.Path(dir_okay=False))
@click.argument("target", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "--output",
    required=True,
    metavar="OUT",
    help="TARGET with the new clip(s); TARGET.bvh: OUT.bvh, its hierarchy with the clip "
    "('-': stdout).",
)
@click.option(
    "--animation",
    "-a",
    "animations",
    multiple=True,
    metavar="A",
    help="Source clip, index or name; repeatable  [default: every clip]",
)
@click.option(
    "--source-map",
    type=click.Path(dir_okay=False),
    metavar="MAP",
    help="Bone map of SOURCE (JSON).",
)
@click.option(
    "--target-map",
    type=click.Path(dir_okay=False),
    metavar="MAP",
    help="Bone map of TARGET (JSON).",
)
@click.option("--no-hips-scale", is_flag=True, help="Hips translation unscaled (ratio 1).")
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True, max=1e6),
    metavar="F",
    help="Keys every 1/F s  [default: the source's key times]",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["glb", "gltf", "vrma", "bvh"]),
    default=None,
    help="vrma: the clip alone as a VRMA; bvh: a BVH TARGET's hierarchy with the clip  "
    "[default: TARGET's container; a BVH TARGET: OUT's extension]",
)
@click.option(
    "--json",
    "as_json",
    is_flag=True,
    help="What was written, the new clips and the bones skipped, as JSON (needs -o FILE).",
)
@click.option(
    "--report",
    type=click.Path(dir_okay=False),
    metavar="FILE",
    help="Write how well it held as JSON: per bone the limb-direction error (median, p90), "
    "bone-length change, lowest feet, hips ratio, what was corrected or unmapped.",
)
@outside_option
def retarget(
    source,
    target,
    output,
    animations,
    source_map,
    target_map,
    no_hips_scale,
    fps,
    fmt,
    as_json,
    report,
    allow_outside,
):
    """Move clips from SOURCE (.vrma, .vrm, humanoid glTF, .bvh) onto TARGET's rig.

    Rotations go through normalized humanoid rotations (VRMC_vrm_animation); bones
    TARGET lacks fold into their children; the hips translation is scaled by the
    ratio of the rigs' rest hips heights. OUT is TARGET plus the new animations; onto
    a .bvh TARGET, OUT.bvh is its hierarchy (names, OFFSETs, channels and their
    rotation orders) with one clip as MOTION (OUT.glb: the BVH as glTF plus the clip).

    \b
    Examples:
      skelcli retarget dance.vrma avatar.vrm -o dancing.vrm
      skelcli retarget walk.bvh avatar.glb -o walking.glb --fps 30
      skelcli retarget avatar.glb cmu_rig.bvh -a Walk -o walk_cmu.bvh
      skelcli retarget rig_a.glb rig_b.glb -a Run --target-map b.json -o b_run.glb
      skelcli retarget dance.vrma avatar.vrm --format vrma -o dance-on-avatar.vrma
    """
    from ..commands.retarget.write import write_retarget

    if as_json and output == "-":
        raise click.UsageError("--json prints to standard output: give -o FILE for the clip")
    write_retarget(
        source,
        target,
        output,
        animations=animations,
        source_map=source_map,
        target_map=target_map,
        hips_scale=not no_hips_scale,
        fps=fps,
        fmt=fmt,
        allow_outside=allow_outside,
        out=sys.stderr if output == "-" else sys.stdout,
        as_json=as_json,
        report=report,
        err=sys.stderr,
    )
