"""Golden outputs of every skelcli command on every fixture (issue 15: proof that moving the
modules of skelcli/ into subpackages changed no byte of any output).

    python benchmarks/golden.py record OUTDIR    # before the move: write every output into OUTDIR
    python benchmarks/golden.py compare OUTDIR   # after it: re-run into a temp dir, compare byte for byte

`record` runs each command line below and writes, per invocation, ``CASE.stdout``, ``CASE.stderr``
(kept apart), ``CASE.exit`` (the exit code) and ``CASE.out~NAME`` for every file the invocation
wrote with ``-o`` (its bytes), plus ``manifest.txt`` (every case and its command line). CASE is
``<fixture path below fixtures/, '/' -> '+'>__<command>__<options>``; command lines over several
files are named after the folder (``dir+lint__check__...``) or ``_cli``. OUTDIR must be outside
the checkout and empty (or absent). `compare` re-runs everything into a temporary directory and
compares every file byte for byte with OUTDIR: it prints each differing, missing or extra file
(with the first lines of a diff) and exits 1, or prints ``N outputs identical`` and exits 0. On
a difference the new outputs are kept (their directory is printed).

Only the public entry is used: the click group ``skelcli.cli:cli``, invoked in-process through
``click.testing.CliRunner`` (with ``prog_name="skelcli"``, as the console script runs it), plus a
few ``python -m skelcli`` subprocesses (the ``__main__`` entry and real pipes). Nothing else of
skelcli is imported, since every other module path is about to change. The case list itself
comes from CLI output (``info --json`` for animation and skin counts, ``tree --json`` for joint
names), so it too is checked: a changed case list shows as missing or extra files.

Commands run with the working directory at the checkout root and fixture paths relative to it.
Everything they write (``-o`` files, pose files) goes to a temporary directory, never into the
checkout; ``SKELCLI_NO_EXT`` and ``SKELCLI_DEBUG`` are removed from the environment (the compiled
kernels are used, and errors stay one line), ``COLUMNS=80`` fixes the help width and no bytecode
is written.

Normalisation (the only edits made to recorded bytes): the temporary directory's absolute path is
replaced by ``<TMP>`` and the checkout's absolute path by ``<ROOT>``, wherever they appear
(stdout, stderr, written files), so that record and compare — different temp dirs — agree. No
other nondeterminism was found: two recordings are otherwise identical (no timestamps; the HTML,
SARIF and JUnit reports carry none).
"""

from __future__ import annotations

import atexit
import difflib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

sys.dont_write_bytecode = (
    True  # nothing written into the checkout (no __pycache__ for moved modules)
)
for _var in ("SKELCLI_NO_EXT", "SKELCLI_DEBUG"):
    os.environ.pop(_var, None)  # before skelcli is imported: the kernels are chosen at import
os.environ["COLUMNS"] = "80"  # the help width, whatever the terminal
# check's result cache in a temp folder, never ./.skelcli_cache of the checkout: the cases run with
# the cache on (the default), so a file checked under several formats is read back from it
os.environ["SKELCLI_CACHE_DIR"] = tempfile.mkdtemp(prefix="skelcli-golden-cache-")
atexit.register(shutil.rmtree, os.environ["SKELCLI_CACHE_DIR"], True)

ROOT = Path(__file__).resolve().parent.parent
FIXTURE_DIRS = [
    "fixtures/models",
    "fixtures/gen",
    "fixtures/lint",
    "fixtures/hostile",
    "fixtures/compressed",
]
VIEW_DIRS = ("fixtures/models/", "fixtures/gen/")  # render's views, pose's formats: these only
CHECK_FORMATS = ["text", "json", "github", "junit", "sarif", "gitlab", "html"]
COMMANDS = ["tree", "fk", "check", "render", "fix", "pose", "info", "diff", "rules"]
MAX_ANIMS_FK = 2  # fk/render/pose --animation: the first two clips of a file

# tokens replaced by the case's output directory / the pose-file directory when a case runs
OUT, POSES = "{OUT}", "{POSES}"


@dataclass
class Case:
    name: str  # deterministic, the stem of its files in OUTDIR
    args: list[str]  # skelcli arguments ({OUT}/..., {POSES}/... substituted when run)
    subprocess: bool = False


@dataclass
class Plan:
    cases: list[Case] = field(default_factory=list)
    names: set[str] = field(default_factory=set)

    def add(
        self,
        stem: str,
        args: list[str],
        variant_args: list[str] | None = None,
        *,
        sub: bool = False,
    ) -> None:
        """A case named ``<stem>__<command>__<options>``; the options slug comes from
        ``variant_args`` (default: ``args`` after the command, minus fixture paths)."""
        cmd = args[0] if args and not args[0].startswith("-") else "cli"
        rest = (
            variant_args
            if variant_args is not None
            else [a for a in args[1:] if not (a == "fixtures" or a.startswith("fixtures/"))]
            if cmd != "cli"
            else args
        )
        name = f"{stem}__{cmd}__{slug(rest)}"
        if sub:
            name += "__subprocess"
        if name in self.names:
            raise SystemExit(f"golden.py: duplicate case name {name}")
        if len(name) > 200:
            raise SystemExit(f"golden.py: case name too long: {name}")
        self.names.add(name)
        self.cases.append(Case(name, args, sub))


def slug(args: list[str]) -> str:
    s = " ".join(a.replace(OUT + "/", "").replace(POSES + "/", "") for a in args) or "default"
    return re.sub(r"[^A-Za-z0-9.,=+%-]+", "_", s).strip("_") or "default"


def stem_of(path: str) -> str:
    return path.removeprefix("fixtures/").replace("/", "+")


def fixtures() -> list[str]:
    found = []
    for d in FIXTURE_DIRS:
        for p in (ROOT / d).rglob("*"):
            if p.is_file() and p.suffix.lower() in (".gltf", ".glb", ".vrm"):
                found.append(p.relative_to(ROOT).as_posix())
    return sorted(found)


# ------------------------------------------------------------------ running the CLI


class Runner:
    """Runs skelcli command lines with the CWD at the checkout root and every written file in
    ``tmp``; returns normalised (stdout, stderr, exit text, {file name: bytes})."""

    def __init__(self, tmp: Path):
        from click.testing import CliRunner

        from skelcli.cli import cli  # the public entry, the only skelcli import

        self.cli, self.runner = cli, CliRunner()
        self.tmp = tmp
        self.poses = tmp / "poses"
        self.poses.mkdir(parents=True, exist_ok=True)
        self.repl = []
        for p in {str(tmp), os.path.realpath(tmp)}:
            self.repl.append((p.encode(), b"<TMP>"))
        for p in {str(ROOT), os.path.realpath(ROOT)}:
            self.repl.append((p.encode(), b"<ROOT>"))
        self.repl.sort(key=lambda r: -len(r[0]))

    def norm(self, data: bytes) -> bytes:
        for a, b in self.repl:
            data = data.replace(a, b)
        return data

    def json_of(self, args: list[str]):
        """Discovery: the JSON a command prints, or None where it fails."""
        r = self.runner.invoke(self.cli, args, prog_name="skelcli")
        if r.exit_code != 0:
            return None
        try:
            return json.loads(r.stdout_bytes)
        except ValueError:
            return None

    def run(self, case: Case):
        out_dir = self.tmp / "out" / case.name
        out_dir.mkdir(parents=True)
        args = [a.replace(OUT, str(out_dir)).replace(POSES, str(self.poses)) for a in case.args]
        if case.subprocess:
            env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
            p = subprocess.run(
                [sys.executable, "-m", "skelcli", *args],
                cwd=ROOT,
                env=env,
                stdin=subprocess.DEVNULL,
                capture_output=True,
            )
            stdout, stderr, exit_text = p.stdout, p.stderr, f"{p.returncode}\n"
        else:
            r = self.runner.invoke(self.cli, args, prog_name="skelcli")
            stdout, stderr, exit_text = r.stdout_bytes, r.stderr_bytes, f"{r.exit_code}\n"
            if r.exception is not None and not isinstance(r.exception, SystemExit):
                # an exception click did not turn into an exit code: its type and message (no
                # traceback, whose module paths are about to change)
                exit_text += f"exception: {type(r.exception).__name__}: {r.exception}\n"
        files = {}
        for p in sorted(out_dir.rglob("*")):
            if p.is_file():
                files[p.relative_to(out_dir).as_posix().replace("/", "+")] = self.norm(
                    p.read_bytes()
                )
        shutil.rmtree(out_dir)
        return self.norm(stdout), self.norm(stderr), self.norm(exit_text.encode()), files


# ------------------------------------------------------------------ the cases


def joint_choice(tree):
    """(a joint name unique in the default hierarchy or None, its glTF node index, another node's
    index) from `tree --json`, or None without a hierarchy."""
    if not tree or not tree.get("hierarchies") or not tree["hierarchies"][0].get("nodes"):
        return None
    nodes = tree["hierarchies"][0]["nodes"]
    names = [n.get("name") for n in nodes]
    named = [n for n in nodes if n.get("name") and names.count(n["name"]) == 1]
    pick = next((n for n in named if n.get("parent", -1) >= 0), named[0] if named else None)
    if pick is None:  # no unique names: key the "name" pose by node index too
        pick = next((n for n in nodes if n.get("parent", -1) >= 0), nodes[0])
    other = next((n for n in nodes if n is not pick), pick)
    return (pick["name"] if pick in named else None), pick["node"], other["node"]


def write_poses(runner: Runner, stem: str, choice) -> None:
    """Pose files for one fixture: keyed by a joint name (by node index where no name is unique),
    by glTF node indices, and a list of two frames ("Hips": an error, where there is no tree)."""
    name, node, other = choice if choice else ("Hips", 0, 1)
    key = name if name is not None else str(node)
    by_name = {"joints": {key: {"rotation": [0, 0, 0.7071068, 0.7071068]}}}
    by_index = {
        "joints": {
            str(other): {"euler": [10, 0, 45], "order": "XYZ", "degrees": True},
            str(node): {"translation": [0, 1, 0], "scale": [1, 1, 1]},
        }
    }
    frames = [
        by_name,
        {"joints": {key: {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0.2], [0, 0, 1, 0], [0, 0, 0, 1]]}}},
    ]
    for suffix, data in (("name", by_name), ("index", by_index), ("list", frames)):
        (runner.poses / f"{stem}.{suffix}.json").write_text(json.dumps(data), encoding="utf-8")


def build_plan(runner: Runner) -> Plan:
    plan = Plan()
    files = fixtures()

    # the CLI itself: help, version, usage errors, rules
    plan.add("_cli", ["--help"])
    plan.add("_cli", ["--version"])
    plan.add("_cli", [], ["no-arguments"])
    for c in COMMANDS:
        plan.add("_cli", [c, "--help"])
    plan.add("_cli", ["nosuchcommand"])
    plan.add("_cli", ["fk"], ["no-model"])
    plan.add("_cli", ["fk", "fixtures/gen/chain.gltf", "--formt", "json"])
    plan.add("_cli", ["fk", "fixtures/gen/chain.gltf", "--time", "1"])
    plan.add("_cli", ["fk", "fixtures/models/Fox/Fox.gltf", "-a", "Wlk"])
    plan.add("_cli", ["fk", "fixtures/gen/chain.gltf", "-f", "csv", "-o", f"{OUT}/out.json"])
    plan.add("_cli", ["tree", "fixtures/nosuchfile.gltf"], ["missing-file"])
    plan.add("_cli", ["tree", "fixtures/gen"], ["directory-as-model"])
    plan.add("_cli", ["check", "fixtures/nosuchdir"], ["missing-path"])
    plan.add("_cli", ["fix", "fixtures/lint/SK206.gltf", "--dry-run", "--diff"])
    plan.add(
        "_cli", ["fix", "fixtures/lint/SK305.gltf", "--recompute-ibm", "--rest-from-bind", "--diff"]
    )
    plan.add("_cli", ["pose", "fixtures/gen/chain.gltf"], ["no-output"])
    for fmt in ("text", "markdown", "json"):
        plan.add("_cli", ["rules", "--format", fmt])
    plan.add("_cli", ["rules", "--format", "xml"])
    # the __main__ entry and real pipes
    plan.add("_cli", ["--version"], sub=True)
    plan.add("_cli", ["tree", "fixtures/gen/chain.gltf"], sub=True)
    plan.add(
        "_cli",
        ["fk", "fixtures/gen/chain.gltf", "-a", "0", "--fps", "4", "-f", "npy", "-o", "-"],
        sub=True,
    )
    plan.add("_cli", ["check", "fixtures/lint", "-f", "json"], sub=True)

    # whole folders (check's default --jobs: processes from 16 files on)
    for d in [*FIXTURE_DIRS, "fixtures"]:
        stem = (
            "dir+" + d.removeprefix("fixtures").strip("/").replace("/", "+")
            if d != "fixtures"
            else "dir+fixtures"
        )
        for fmt in CHECK_FORMATS:
            plan.add(stem, ["check", d, "--format", fmt])
        plan.add(stem, ["check", d, "--statistics"])
        plan.add(stem, ["check", d, "--statistics", "--format", "json"])
    plan.add("dir+lint", ["check", "fixtures/lint", "-j", "1", "--format", "json"])
    plan.add("dir+lint", ["check", "fixtures/lint", "--shard", "2/3"])
    plan.add(
        "dir+lint",
        ["check", "fixtures/lint", "--select", "SK3", "--ignore", "SK305", "--fail-on", "warning"],
    )
    plan.add("dir+lint", ["check", "fixtures/lint", "--tolerance", "1e-3", "--format", "json"])
    plan.add("dir+lint", ["check", "fixtures/lint", "--format", "html", "-o", f"{OUT}/report.html"])
    plan.add(
        "dir+lint", ["check", "fixtures/lint", "--format", "sarif", "-o", f"{OUT}/report.sarif"]
    )
    plan.add("dir+fixtures", ["check", "fixtures/**/*.glb"], ["glob=**+*.glb"])
    plan.add(
        "dir+fixtures",
        ["check", "fixtures/gen", "fixtures/hostile", "--format", "junit"],
        ["gen+hostile", "--format", "junit"],
    )

    for f in files:
        stem = stem_of(f)
        info = runner.json_of(["info", f, "--json"])
        tree = runner.json_of(["tree", f, "--json"])
        n_anims = len(info["animations"]) if info else 0  # info fails: no clip cases
        n_skins = len(info["skins"]) if info else 0
        choice = joint_choice(tree)
        write_poses(runner, stem, choice)
        visual = f.startswith(VIEW_DIRS)
        ext = Path(f).suffix.lower()
        pose_name, pose_index, pose_list = (
            f"{POSES}/{stem}.{s}.json" for s in ("name", "index", "list")
        )

        # info
        plan.add(stem, ["info", f])
        plan.add(stem, ["info", f, "--json"])
        plan.add(stem, ["info", f, "--json", "-o", f"{OUT}/info.json"])

        # tree
        plan.add(stem, ["tree", f])
        plan.add(stem, ["tree", f, "--json"])
        plan.add(stem, ["tree", f, "--scene"])
        plan.add(stem, ["tree", f, "--scene", "--json"])
        plan.add(stem, ["tree", f, "--json", "-o", f"{OUT}/tree.json"])
        for s in range(1, n_skins):
            plan.add(stem, ["tree", f, "--skin", str(s)])
        for a in range(n_anims):
            plan.add(stem, ["tree", f, "--animation", str(a)])
            plan.add(stem, ["tree", f, "--scene", "--animation", str(a), "--json"])
        if n_anims:
            anim_name = info["animations"][0].get("name") if info else None
            if anim_name:
                plan.add(
                    stem, ["tree", f, "--animation", anim_name], ["--animation", "<name-of-0>"]
                )

        # fk
        plan.add(stem, ["fk", f])
        plan.add(stem, ["fk", f, "-o", f"{OUT}/fk.txt"])
        for fmt in ("json", "csv", "npy"):
            plan.add(stem, ["fk", f, "--format", fmt, "-o", f"{OUT}/fk.{fmt}"])
        plan.add(stem, ["fk", f, "-o", f"{OUT}/fk-by-ext.npy"])
        plan.add(stem, ["fk", f, "--format", "npy", "-o", "-"])
        plan.add(stem, ["fk", f, "--format", "json"])
        plan.add(stem, ["fk", f, "--format", "csv"])
        plan.add(stem, ["fk", f, "--skinning"])
        plan.add(stem, ["fk", f, "--skinning", "--format", "json", "-o", f"{OUT}/skinning.json"])
        plan.add(stem, ["fk", f, "--decompose"])
        plan.add(stem, ["fk", f, "--decompose", "--format", "json", "-o", f"{OUT}/decomposed.json"])
        plan.add(
            stem,
            [
                "fk",
                f,
                "--decompose",
                "--euler-order",
                "ZYX",
                "--format",
                "csv",
                "-o",
                f"{OUT}/decomposed.csv",
            ],
        )
        plan.add(stem, ["fk", f, "--scene"])
        plan.add(stem, ["fk", f, "--scene", "--format", "npy", "-o", f"{OUT}/scene.npy"])
        for s in range(1, n_skins):
            plan.add(stem, ["fk", f, "--skin", str(s), "--format", "json"])
        for a in range(min(n_anims, MAX_ANIMS_FK)):
            plan.add(stem, ["fk", f, "--animation", str(a)])
            plan.add(stem, ["fk", f, "--animation", str(a), "--time", "0", "--time", "0.5"])
            plan.add(
                stem,
                [
                    "fk",
                    f,
                    "--animation",
                    str(a),
                    "--time",
                    "0,0.5",
                    "--format",
                    "json",
                    "-o",
                    f"{OUT}/anim.json",
                ],
            )
            plan.add(
                stem,
                [
                    "fk",
                    f,
                    "--animation",
                    str(a),
                    "--time",
                    "0.5",
                    "--skinning",
                    "--format",
                    "csv",
                    "-o",
                    f"{OUT}/anim.csv",
                ],
            )
        if n_anims:
            plan.add(
                stem,
                [
                    "fk",
                    f,
                    "--animation",
                    "0",
                    "--fps",
                    "4",
                    "--format",
                    "npy",
                    "-o",
                    f"{OUT}/anim.npy",
                ],
            )
            plan.add(stem, ["fk", f, "--scene", "--animation", "0", "--time", "0.5", "--decompose"])
        if choice and choice[0] is not None:
            plan.add(stem, ["fk", f, "--relative-to", choice[0]], ["--relative-to", "<joint-name>"])
        if choice:
            plan.add(
                stem,
                ["fk", f, "--relative-to", str(choice[1]), "--format", "json"],
                ["--relative-to", "<joint-node>", "--format", "json"],
            )
        plan.add(stem, ["fk", f, "--pose", pose_name])
        plan.add(
            stem, ["fk", f, "--pose", pose_index, "--format", "json", "-o", f"{OUT}/pose.json"]
        )
        plan.add(stem, ["fk", f, "--pose", pose_name, "--skinning", "--decompose"])
        if n_anims:
            plan.add(
                stem,
                [
                    "fk",
                    f,
                    "--pose",
                    pose_name,
                    "--animation",
                    "0",
                    "--time",
                    "0.5",
                    "--format",
                    "json",
                ],
            )
            plan.add(stem, ["fk", f, "--pose", pose_list, "--animation", "0", "--time", "0.5"])
        else:
            plan.add(stem, ["fk", f, "--pose", pose_list])

        # check, one file
        for fmt in CHECK_FORMATS:
            plan.add(stem, ["check", f, "--format", fmt])
        plan.add(stem, ["check", f, "--statistics"])
        plan.add(stem, ["check", f, "--statistics", "--format", "json"])
        plan.add(
            stem, ["check", f, "--fail-on", "info", "--format", "sarif", "-o", f"{OUT}/check.sarif"]
        )
        if f.startswith(("fixtures/lint/", "fixtures/models/")):
            plan.add(
                stem,
                ["check", f, "--select", "SK2,SK3", "--ignore", "SK305", "--fail-on", "warning"],
            )
            plan.add(stem, ["check", f, "--tolerance", "1e-3", "--format", "json"])

        # render
        plan.add(stem, ["render", f, "-o", f"{OUT}/render.svg"])
        if visual:
            plan.add(stem, ["render", f])
            for view in ("front", "back", "left", "right", "top", "iso"):
                plan.add(stem, ["render", f, "--view", view, "-o", f"{OUT}/render.svg"])
            plan.add(stem, ["render", f, "--no-labels", "-o", f"{OUT}/render.svg"])
            plan.add(stem, ["render", f, "--no-axes", "--labels", "-o", f"{OUT}/render.svg"])
            plan.add(stem, ["render", f, "--bind", "-o", f"{OUT}/render.svg"])
            plan.add(
                stem,
                ["render", f, "--bind", "--view", "iso", "--no-axes", "-o", f"{OUT}/render.svg"],
            )
            plan.add(stem, ["render", f, "--no-lint", "--axes", "-o", f"{OUT}/render.svg"])
            plan.add(
                stem,
                [
                    "render",
                    f,
                    "--lint",
                    "--bind",
                    "--no-labels",
                    "--view",
                    "left",
                    "-o",
                    f"{OUT}/render.svg",
                ],
            )
            plan.add(stem, ["render", f, "--scene", "-o", f"{OUT}/render.svg"])
            plan.add(stem, ["render", f, "--pose", pose_name, "-o", f"{OUT}/render.svg"])
            for a in range(min(n_anims, MAX_ANIMS_FK)):
                plan.add(
                    stem,
                    [
                        "render",
                        f,
                        "--animation",
                        str(a),
                        "--time",
                        "0.5",
                        "-o",
                        f"{OUT}/render.svg",
                    ],
                )
            if n_anims:
                plan.add(
                    stem,
                    [
                        "render",
                        f,
                        "--animation",
                        "0",
                        "--time",
                        "0,0.5,1",
                        "-o",
                        f"{OUT}/render.svg",
                    ],
                )
                plan.add(
                    stem,
                    [
                        "render",
                        f,
                        "--animation",
                        "0",
                        "--fps",
                        "4",
                        "--no-labels",
                        "--view",
                        "left",
                        "-o",
                        f"{OUT}/render.svg",
                    ],
                )
        else:
            plan.add(stem, ["render", f, "--bind", "--view", "iso", "-o", f"{OUT}/render.svg"])

        # fix
        plan.add(stem, ["fix", f, "--dry-run"])
        plan.add(stem, ["fix", f, "--diff"])
        plan.add(stem, ["fix", f, "-o", f"{OUT}/fixed{ext}"])
        plan.add(stem, ["fix", f, "--select", "SK6", "--diff"])
        plan.add(stem, ["fix", f, "--recompute-ibm", "--diff"])
        plan.add(stem, ["fix", f, "--recompute-ibm", "-o", f"{OUT}/fixed{ext}"])
        plan.add(stem, ["fix", f, "--rest-from-bind", "--dry-run"])
        plan.add(stem, ["fix", f, "--rest-from-bind", "-o", f"{OUT}/fixed{ext}"])
        if ext == ".gltf":
            plan.add(stem, ["fix", f, "-o", f"{OUT}/fixed.glb"])

        # pose (meshes via trimesh)
        plan.add(stem, ["pose", f, "-o", f"{OUT}/posed.glb"])
        plan.add(stem, ["pose", f, "-o", f"{OUT}/posed.obj"])
        if visual:
            plan.add(stem, ["pose", f, "--skeleton", "-o", f"{OUT}/posed.glb"])
            plan.add(stem, ["pose", f, "--skeleton", "-o", f"{OUT}/posed.gltf"])
            plan.add(stem, ["pose", f, "-o", f"{OUT}/posed.ply"])
            plan.add(stem, ["pose", f, "-o", f"{OUT}/posed.stl"])
            plan.add(stem, ["pose", f, "--pose", pose_name, "-o", f"{OUT}/posed.obj"])
            for a in range(min(n_anims, MAX_ANIMS_FK)):
                plan.add(
                    stem,
                    ["pose", f, "--animation", str(a), "--time", "0.5", "-o", f"{OUT}/posed.glb"],
                )

        # diff against itself (the other pairs below)
        plan.add(stem, ["diff", f, f], ["self"])
        plan.add(stem, ["diff", f, f, "--json"], ["self", "--json"])
        for s in range(1, n_skins):
            plan.add(stem, ["diff", f, f, "--skin", str(s)], ["self", "--skin", str(s)])

    # diff pairs
    models = [f for f in files if f.startswith("fixtures/models/")]
    for a in models:
        for b in models:
            if a != b:
                plan.add(stem_of(a), ["diff", a, b], ["vs", stem_of(b)])
    compressed = [
        f for f in files if f.startswith("fixtures/compressed/models/") and f.endswith(".glb")
    ]
    for c in compressed:
        base = Path(c).name.split(".")[0]
        orig = next((m for m in models if Path(m).stem == base), None) or (
            "fixtures/compressed/models/defects.gltf" if base == "defects" else None
        )
        if orig:
            plan.add(stem_of(orig), ["diff", orig, c], ["vs", stem_of(c)])
            plan.add(stem_of(orig), ["diff", orig, c, "--json"], ["vs", stem_of(c), "--json"])
        if ".twin." in c:
            packed = c.replace(".twin.", ".")
            plan.add(stem_of(packed), ["diff", packed, c], ["vs", stem_of(c)])
    lint = [f for f in files if f.startswith("fixtures/lint/") and not f.endswith("/clean.gltf")]
    for f in lint:
        plan.add("lint+clean.gltf", ["diff", "fixtures/lint/clean.gltf", f], ["vs", stem_of(f)])
        plan.add(
            "lint+clean.gltf",
            ["diff", "fixtures/lint/clean.gltf", f, "--json"],
            ["vs", stem_of(f), "--json"],
        )
    plan.add(
        "lint+clean.gltf",
        ["diff", "fixtures/lint/clean.gltf", "fixtures/lint/SK305.gltf", "--tolerance", "0.5"],
        ["vs", "lint+SK305.gltf", "--tolerance", "0.5"],
    )
    plan.add(
        "lint+clean.gltf",
        ["diff", "fixtures/lint/clean.gltf", "fixtures/lint/SK305.gltf", "-o", f"{OUT}/diff.txt"],
        ["vs", "lint+SK305.gltf", "-o", "diff.txt"],
    )
    plan.add(
        "gen+chain.gltf",
        ["diff", "fixtures/gen/chain.gltf", "fixtures/gen/shuffled.gltf"],
        ["vs", "gen+shuffled.gltf"],
    )
    return plan


# ------------------------------------------------------------------ record / compare


def record(outdir: Path) -> int:
    """Run every case, writing its outputs into ``outdir``; returns the number of files."""
    start = time.perf_counter()
    os.chdir(ROOT)
    tmp = Path(tempfile.mkdtemp(prefix="golden-run-"))
    try:
        runner = Runner(tmp)
        plan = build_plan(runner)
        outdir.mkdir(parents=True, exist_ok=True)
        manifest = []
        count = 0
        for case in plan.cases:
            stdout, stderr, exit_text, files = runner.run(case)
            entries = {".stdout": stdout, ".stderr": stderr, ".exit": exit_text}
            entries.update({f".out~{n}": b for n, b in files.items()})
            for suffix, data in entries.items():
                (outdir / (case.name + suffix)).write_bytes(data)
                count += 1
            manifest.append(
                f"{case.name}\t{'python -m ' if case.subprocess else ''}skelcli "
                f"{' '.join(case.args)}\n"
            )
        (outdir / "manifest.txt").write_text("".join(manifest), encoding="utf-8")
        count += 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(
        f"{len(plan.cases)} command lines, {count} outputs in {time.perf_counter() - start:.1f} s",
        file=sys.stderr,
    )
    return count


def _check_outdir(outdir: Path) -> None:
    real = Path(os.path.realpath(outdir))
    if real == ROOT or ROOT in real.parents:
        raise SystemExit(f"golden.py: OUTDIR must be outside the checkout ({ROOT})")


def _short_diff(a: bytes, b: bytes, limit: int = 12) -> str:
    try:
        la, lb = a.decode("utf-8").splitlines(), b.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        return f"    (binary: {len(a)} bytes recorded, {len(b)} bytes now)"
    lines = list(difflib.unified_diff(la, lb, "recorded", "now", n=1, lineterm=""))
    more = len(lines) - limit
    return "\n".join("    " + line[:200] for line in lines[:limit]) + (
        f"\n    ... {more} more lines" if more > 0 else ""
    )


def compare(outdir: Path) -> int:
    if not outdir.is_dir():
        raise SystemExit(f"golden.py: {outdir}: no such directory (run `record` first)")
    new = Path(tempfile.mkdtemp(prefix="golden-compare-"))
    record(new)
    old_files = {p.name for p in outdir.iterdir() if p.is_file()}
    new_files = {p.name for p in new.iterdir() if p.is_file()}
    bad = 0
    for name in sorted(old_files | new_files):
        if name not in new_files:
            print(f"missing: {name} (recorded, not produced now)")
            bad += 1
        elif name not in old_files:
            print(f"extra: {name} (produced now, not recorded)")
            bad += 1
        else:
            a, b = (outdir / name).read_bytes(), (new / name).read_bytes()
            if a != b:
                print(f"differs: {name}")
                print(_short_diff(a, b))
                bad += 1
    if bad:
        print(
            f"{bad} of {len(old_files | new_files)} outputs differ or are missing; "
            f"the new outputs are in {new}"
        )
        return 1
    shutil.rmtree(new, ignore_errors=True)
    print(f"{len(old_files)} outputs identical")
    return 0


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in ("record", "compare"):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    mode, outdir = argv[0], Path(argv[1]).absolute()
    _check_outdir(outdir)
    if mode == "record":
        if outdir.exists() and any(outdir.iterdir()):
            raise SystemExit(f"golden.py: {outdir} is not empty (remove it, or record elsewhere)")
        n = record(outdir)
        print(f"recorded {n} outputs in {outdir}")
        return 0
    return compare(outdir)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
