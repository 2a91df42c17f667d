"""The command line: thin click wrappers over the library."""

from __future__ import annotations

import os
import sys

import click

from . import __version__
from .clikit import (
    CONTEXT,
    Group,
    map_option,
    open_asset,
    output_format,
    outside_option,
    parse_times,
    posed,
    scene_option,
    selection,
    skin_arg,
    skin_option,
    time_option,
)
from .model import kernels


@click.group(cls=Group, context_settings=CONTEXT)
@click.version_option(
    __version__,
    "-V",
    "--version",
    prog_name="skelcli",
    message=f"%(prog)s %(version)s ({kernels.description})",
)
@click.option(
    "--debug", is_flag=True, envvar="SKELCLI_DEBUG", help="Show Python tracebacks on errors."
)
def cli(debug: bool) -> None:
    """Inspect the skeletons inside glTF 2.0 assets.

    \b
    Examples:
      skelcli tree model.glb                  joint hierarchy of every skin
      skelcli fk model.glb --format json      world matrices of skin 0
      skelcli fk --pose pose.json             FK of a pose file
    """


@cli.command(context_settings=CONTEXT)
@click.argument("model", type=click.Path(dir_okay=False))
@skin_option
@scene_option
@click.option("--animation", "-a", metavar="A", help="Mark joints by what this clip drives.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON.")
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout).")
@outside_option
def tree(model, skin, scene, animation, as_json, output, allow_outside):
    """Print the joint hierarchy of every skin (or of the scene) as a tree.

    Each line: name, flat (depth-sorted) index, glTF node index; non-joint nodes
    between joints are marked. With --animation, joints are marked revolute
    (rotation), prismatic (translation), revolute+prismatic, or +scale.

    \b
    Examples:
      skelcli tree Fox.gltf
      skelcli tree Fox.gltf --animation Walk
      skelcli tree scene.glb --scene --json
    """
    from .commands.tree.render import tree_json_text, tree_text
    from .commands.tree.report import tree_report
    from .output.atomic import atomic_output

    if skin is not None and scene:
        raise click.UsageError("--skin and --scene exclude each other")
    report = tree_report(
        open_asset(model, allow_outside), skin_arg(skin), scene, skin_arg(animation)
    )
    with atomic_output(output, protect=(model,)) as out:
        if as_json:
            out.write(tree_json_text(report) + "\n")
        else:
            tree_text(report, out)


@cli.command(context_settings=CONTEXT)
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
    from .commands.fk.render import fk_npy, fk_text
    from .commands.fk.report import fk_report
    from .output.atomic import atomic_output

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
        animation=skin_arg(animation),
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


@cli.command(context_settings=CONTEXT)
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
      skelcli check "assets/**/*.glb" --format sarif -o skelcli.sarif
      skelcli check assets/ --select SK2 --fail-on warning --jobs 4 --shard 1/4
      skelcli check assets/ --statistics
      skelcli check assets/ --format html -o report.html
      skelcli check rig.glb --humanoid --map rig-map.json
    """
    from .commands.check.command import run_check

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
    )
    click.get_current_context().exit(code)


@cli.command(context_settings=CONTEXT)
@click.option(
    "--format",
    "-f",
    "fmt",
    type=click.Choice(["text", "markdown", "json"]),
    default="text",
    show_default=True,
)
def rules(fmt):
    """List the rules of `skelcli check` (markdown: the README table)."""
    from .commands.check.command import run_rules

    run_rules(fmt, sys.stdout)


@cli.command(context_settings=CONTEXT)
@click.argument("model", required=False, type=click.Path(dir_okay=False))
@skin_option
@scene_option
@click.option(
    "--pose", "pose_path", metavar="POSE", type=click.Path(dir_okay=False), help="Pose JSON file."
)
@click.option("--animation", "-a", metavar="A", help="Animation index or name.")
@time_option
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True, max=1e6),
    metavar="F",
    help="A contact sheet: every 1/F s of the clip, both ends included.",
)
@click.option(
    "--view",
    type=click.Choice(["front", "back", "left", "right", "top", "iso"]),
    default="front",
    show_default=True,
    help="Orthographic view (+Y up, +Z front; iso: a fixed oblique view).",
)
@click.option(
    "--axes/--no-axes", default=True, show_default=True, help="Local x/y/z axes (red/green/blue)."
)
@click.option("--labels/--no-labels", default=True, show_default=True, help="Joint names.")
@click.option("--bind", is_flag=True, help="Overlay the bind pose (each joint at inverse(IBM)).")
@click.option(
    "--lint/--no-lint",
    default=True,
    show_default=True,
    help="Highlight joints flagged by `skelcli check`, with a legend of rule codes.",
)
@click.option("-o", "--output", default="-", metavar="OUT.svg", help="Output file ('-': stdout).")
@outside_option
def render(
    model,
    skin,
    scene,
    pose_path,
    animation,
    times,
    fps,
    view,
    axes,
    labels,
    bind,
    lint,
    output,
    allow_outside,
):
    """Draw the skeleton as an SVG picture: bones, joints, local axes, names.

    Several times (--time a,b,c or --fps) give a contact sheet, one small frame per time.

    \b
    Examples:
      skelcli render Fox.gltf -o fox.svg
      skelcli render Fox.gltf --bind --view iso -o fox-bind.svg
      skelcli render Fox.gltf -a Walk --fps 4 --no-labels -o walk.svg
      skelcli render --pose pose.json -o - | rsvg-convert > pose.png
    """
    from .commands.render import MAX_FRAMES, run_render
    from .output.atomic import atomic_output

    asset, sk, clip, t, pose, protect = posed(
        model, pose_path, skin, scene, animation, times, fps, allow_outside, max_frames=MAX_FRAMES
    )
    findings = None
    if lint:
        from .commands.check import lint_file

        findings = lint_file(asset.path)
    text = run_render(
        asset,
        sk,
        clip=clip,
        times=t,
        pose=pose,
        view=view,
        axes=axes,
        labels=labels,
        bind=bind,
        findings=findings,
    )
    with atomic_output(output, protect=protect) as out:
        out.write(text)


@cli.command(context_settings=CONTEXT)
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON.")
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout).")
@outside_option
def info(model, as_json, output, allow_outside):
    """Summarise a file: skins, animations, meshes, extensions.

    \b
    Examples:
      skelcli info Fox.gltf
      skelcli info Fox.gltf --json | jq '.skins[0].joints'
    """
    from .commands.info import info_json, info_table, summarize
    from .output.atomic import atomic_output

    asset = open_asset(model, allow_outside)
    report = summarize(asset, model)
    protect = (model, *map(str, getattr(asset, "input_files", ())))
    with atomic_output(output, protect=protect) as out:
        out.write(info_json(report) if as_json else info_table(report))


@cli.command(context_settings=CONTEXT)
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
    from .commands.pose import run_pose

    if time is not None and animation is None:
        raise click.UsageError("--time needs --animation")
    asset, sk, clip, t, pose_frames, protect = posed(
        model,
        pose_path,
        skin,
        False,
        animation,
        (repr(time),) if time is not None else (),
        None,
        allow_outside,
    )
    if pose_frames and len(pose_frames) > 1:
        raise click.UsageError("pose exports one pose: the pose file holds a list")
    run_pose(
        asset,
        clip=clip,
        time=t[0] if t else None,
        pose=pose_frames,
        skeleton=skeleton,
        output=output,
        protect=protect,
        skin=skin_arg(skin),
    )


@cli.command(context_settings=CONTEXT)
@click.argument("model", type=click.Path(dir_okay=False))
@click.option(
    "--select", multiple=True, metavar="CODES", help="Only these repairs (rule codes, prefixes)."
)
@click.option("--ignore", multiple=True, metavar="CODES", help="Skip these repairs.")
@click.option("--dry-run", is_flag=True, help="Say what would be fixed; write nothing.")
@click.option(
    "--diff", "show_diff", is_flag=True, help="Print every change, per repair; write nothing."
)
@click.option("-o", "--output", metavar="OUT", help="Write the fixed file here (GLB stays GLB).")
@click.option("--in-place", is_flag=True, help="Overwrite MODEL (the only way to).")
@click.option(
    "--recompute-ibm",
    is_flag=True,
    help="SK305: inverse bind matrices = inverse(rest world) (written where the skin has none).",
)
@click.option(
    "--rest-from-bind", is_flag=True, help="SK305: joint rest TRS from the bind pose of the IBMs."
)
@outside_option
def fix(
    model,
    select,
    ignore,
    dry_run,
    show_diff,
    output,
    in_place,
    recompute_ibm,
    rest_from_bind,
    allow_outside,
):
    """Repair what `skelcli check` flags as fixable, keeping every other byte.

    Repairs: SK206 rest rotations and SK601 rotation keys normalised, SK608/SK610 rotation
    keys made sign-continuous, SK503 skin weights normalised, SK308 unused repeated joints removed;
    SK305 with --recompute-ibm or --rest-from-bind. Exit codes: 0 done (or nothing to fix),
    1 some repair refused, 2 errors.

    \b
    Examples:
      skelcli fix model.glb --diff
      skelcli fix model.gltf -o fixed.gltf
      skelcli fix model.glb --select SK601,SK608 --in-place
      skelcli fix model.glb --recompute-ibm -o rebound.glb
    """
    from .commands.fix.render import run_fix

    if dry_run and show_diff:
        raise click.UsageError("--dry-run and --diff exclude each other")
    code = run_fix(
        model,
        select=select,
        ignore=ignore,
        dry_run=dry_run,
        diff=show_diff,
        output=output,
        in_place=in_place,
        recompute_ibm=recompute_ibm,
        rest_from_bind=rest_from_bind,
        allow_outside=allow_outside,
        out=sys.stdout,
    )
    click.get_current_context().exit(code)


@cli.command(context_settings=CONTEXT)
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
    from .commands.diff import DEFAULT_TOLERANCE, diff_json, diff_report, diff_text
    from .model.loader import load
    from .output.atomic import atomic_output

    report = diff_report(
        load(a, allow_outside=allow_outside),
        load(b, allow_outside=allow_outside),
        skin=skin_arg(skin),
        tolerance=tolerance or DEFAULT_TOLERANCE,
        humanoid=humanoid,
    )
    with atomic_output(output, protect=(a, b)) as out:
        out.write(diff_json(report) if as_json else diff_text(report))
    click.get_current_context().exit(0 if report.verdict == "identical" else 1)


@cli.command(context_settings=CONTEXT)
@click.argument("model", type=click.Path(dir_okay=False))
@skin_option
@map_option
@click.option("--auto", is_flag=True, help="An automatic map even where the file has its own.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON (what --map reads).")
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout); JSON.")
@outside_option
def humanoid(model, skin, map_file, auto, as_json, output, allow_outside):
    """Which node is each VRM humanoid bone: the file's map (VRM 1.0, VRM 0.x, VRMA), else automatic.

    \b
    Examples:
      skelcli humanoid avatar.vrm
      skelcli humanoid rig.glb --json -o rig-map.json
      skelcli humanoid rig.glb --map fixed-map.json
    """
    from .commands.humanoid import humanoid_json, humanoid_report, humanoid_table
    from .output.atomic import atomic_output

    asset = open_asset(model, allow_outside)
    report = humanoid_report(asset, model, skin=skin_arg(skin), map_file=map_file, auto=auto)
    with atomic_output(output, protect=(model, *(p for p in (map_file,) if p))) as out:
        out.write(humanoid_json(report) if as_json or output != "-" else humanoid_table(report))


@cli.command(context_settings=CONTEXT)
@click.argument("source", type=click.Path(dir_okay=False))
@click.argument("target", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "--output",
    required=True,
    metavar="OUT",
    help="TARGET with the new clip(s) ('-': stdout).",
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
    type=click.Choice(["glb", "gltf", "vrma"]),
    default=None,
    help="vrma: the clip alone as a VRMA  [default: TARGET's container]",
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
    allow_outside,
):
    """Move clips from SOURCE (.vrma, .vrm, humanoid glTF, .bvh) onto TARGET's rig.

    Rotations go through normalized humanoid rotations (VRMC_vrm_animation); bones
    TARGET lacks fold into their children; the hips translation is scaled by the
    ratio of the rigs' rest hips heights. OUT is TARGET plus the new animations.

    \b
    Examples:
      skelcli retarget dance.vrma avatar.vrm -o dancing.vrm
      skelcli retarget walk.bvh avatar.glb -o walking.glb --fps 30
      skelcli retarget rig_a.glb rig_b.glb -a Run --target-map b.json -o b_run.glb
      skelcli retarget dance.vrma avatar.vrm --format vrma -o dance-on-avatar.vrma
    """
    import sys

    from .commands.retarget.write import write_retarget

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
    )


@cli.command(context_settings=CONTEXT)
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
    from .commands.export import export_bvh
    from .output.atomic import atomic_output

    asset = open_asset(model, allow_outside)
    result = export_bvh(
        asset, animation=skin_arg(animation), skin=skin_arg(skin), fps=fps, euler=euler
    )
    with atomic_output(output, protect=(model, *map(str, asset.input_files))) as out:
        out.write(result.text)


# numpy's OpenBLAS starts a thread per core when it loads, and they spin: on 2 cores that is
# ≈ 50 ms of start-up and 100 ms of CPU taken from the --jobs workers, for a tool whose
# matrices are 3×3 and 4×4 (LAPACK per matrix, FK in C): BLAS threads never pay. A setting
# of the user's own wins.
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")


def run() -> int | str | None:
    """The command line of this process (``sys.argv``); the exit code, as SystemExit carries it."""
    for var in BLAS_THREADS:
        os.environ.setdefault(var, "1")
    try:
        cli(prog_name="skelcli")
    except SystemExit as e:
        return e.code
    return 0


def main() -> None:
    """The console script: ``run``, then exit as Python would, without its teardown. Freeing
    numpy's and the rules' objects one by one costs ≈ 15 ms, a tenth of a small command, and
    nothing of skelcli needs it: every file it writes is closed and renamed by then. The atexit
    handlers still run; output is flushed first (a reader that went away reads as success, as
    for the commands)."""
    import atexit

    code = run()
    if sys.getprofile() is not None or sys.gettrace() is not None:
        sys.exit(code)  # a profiler or debugger reports when the interpreter ends: let it
    if code is not None and not isinstance(code, int):
        print(code, file=sys.stderr)
        code = 1
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (BrokenPipeError, ValueError):  # closed or gone: nothing is left to say
            pass
        except OSError:
            code = code or 1
    os._exit(code or 0)


if __name__ == "__main__":
    main()
