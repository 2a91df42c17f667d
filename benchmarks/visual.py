"""Issue 11 benchmark: `render` of a 200-joint rig and `pose` of a 50,000-vertex skinned mesh,
as ratios to `fk` of the same pose (rest) of the same file, measured in the same run.

    python benchmarks/visual.py               # prints a Markdown table
    python benchmarks/visual.py --repeat 11

Whole processes (wall and CPU, median, interleaved, one warm-up round; see run.py), plus the
library calls in-process (FK alone vs drawing the SVG vs skinning the vertices).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import gen  # noqa: E402
from run import CPU, SKELCLI, compare, inproc, ms  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    data = gen.DEFAULT
    data.mkdir(parents=True, exist_ok=True)
    rig, mesh = data / "rig_200.glb", data / "rig_200_mesh_50k.glb"
    if not (rig.exists() and mesh.exists()):
        gen.rig_files(data)
    out = Path(tempfile.mkdtemp())
    rows = []
    cmds = {
        "fk rig_200 (table)": [SKELCLI, "fk", rig, "-o", out / "fk.txt"],
        "render rig_200 --no-lint": [SKELCLI, "render", rig, "--no-lint", "-o", out / "a.svg"],
        "render rig_200 (with lint)": [SKELCLI, "render", rig, "-o", out / "b.svg"],
        "render rig_200 --bind --view iso --no-lint": [
            SKELCLI,
            "render",
            rig,
            "--bind",
            "--view",
            "iso",
            "--no-lint",
            "-o",
            out / "c.svg",
        ],
    }
    rows += table(
        compare({k: list(map(str, v)) for k, v in cmds.items()}, args.repeat), "fk rig_200 (table)"
    )
    cmds = {
        "fk rig_200_mesh_50k (table)": [SKELCLI, "fk", mesh, "-o", out / "fk2.txt"],
        "pose rig_200_mesh_50k -o .glb": [SKELCLI, "pose", mesh, "-o", out / "p.glb"],
        "pose rig_200_mesh_50k -o .ply": [SKELCLI, "pose", mesh, "-o", out / "p.ply"],
        "pose rig_200_mesh_50k --skeleton -o .glb": [
            SKELCLI,
            "pose",
            mesh,
            "--skeleton",
            "-o",
            out / "q.glb",
        ],
    }
    rows += table(
        compare({k: list(map(str, v)) for k, v in cmds.items()}, args.repeat),
        "fk rig_200_mesh_50k (table)",
    )
    rows += library(rig, mesh, args.repeat)
    print("| what | wall | ratio to fk (wall) | CPU | ratio to fk (CPU) |\n|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


def table(times: dict[str, float], base: str) -> list[list[str]]:
    return [
        [k, ms(v), f"{v / times[base]:.2f}×", ms(CPU[k]), f"{CPU[k] / CPU[base]:.2f}×"]
        for k, v in times.items()
    ]


def library(rig: Path, mesh: Path, repeat: int) -> list[list[str]]:
    import skelcli
    from skelcli.commands import render
    from skelcli.model import skinning

    a, m = skelcli.load(rig), skelcli.load(mesh)
    sk = a.skeleton(0)

    def draw():
        render.svg(render.picture(a, sk))

    def posed():
        skinning.posed_primitives(m)

    t = inproc(
        {
            "fk": lambda: sk.world(),
            "draw": draw,
            "fk50": lambda: m.skeleton(0).world(),
            "skin": posed,
        },
        repeat,
    )
    return [
        ["library: sk.world() (200 joints)", ms(t["fk"]), "1.00×", "", ""],
        [
            "library: render.svg(render.picture(...))",
            ms(t["draw"]),
            f"{t['draw'] / t['fk']:.0f}×",
            "",
            "",
        ],
        [
            "library: posed_primitives (50k vertices, decode + LBS)",
            ms(t["skin"]),
            f"{t['skin'] / t['fk50']:.0f}× (FK of the same rig: {ms(t['fk50'])})",
            "",
            "",
        ],
    ]


if __name__ == "__main__":
    main()
