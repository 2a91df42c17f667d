"""`skelcli humanoid`, the SK7xx check rules, `diff` through humanoid maps and `info`'s coverage,
on the real VRM 1.0 sample, a VRM 0.x file made from it, the VRMA clip and the production rigs;
defects planted into the sample (its JSON chunk edited) are found at their bone."""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import pytest
from click.testing import CliRunner
from gltfgen import glb

from skelcli.cli import cli
from skelcli.model.humanoid.bones import BONE_NAMES, REQUIRED, V1_TO_V0
from skelcli.model.humanoid.names import conventions, reverse_table

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(__file__).resolve().parents[2] / "shared" / "corpus"
VRM1 = SHARED / "vrm" / "VRMC_materials_mtoon_UV_Animation_Test.vrm"
VRMA = SHARED / "vrm" / "test.vrma"
PROD = SHARED / "production"
PTR = "/extensions/VRMC_vrm/humanoid/humanBones/"

# The real humanoid map of each production rig (glTF node indices), decided from its tree:
# Godot's player has no hand joints (the forearms end the arms); the Quaternius robot's legs
# and spine branch off "Body" (the VRM hips; its "Hips" joint is a non-humanoid node between
# Body and the Abdomen), its feet are IK-style joints under the root (not below the shins)
# and its fingers hang off the forearm (no hand: no fingers); the bunny's single thumb bone is
# the first thumb joint (metacarpal in VRM 1.0), "fingers" is a mitten (no finger of its own).
PRODUCTION = {
    "GodotPlatformerPlayer/player.glb": (
        {
            "hips": 16,
            "spine": 9,
            "chest": 8,
            "neck": 3,
            "head": 1,
            "leftUpperLeg": 15,
            "leftLowerLeg": 14,
            "leftFoot": 13,
            "rightUpperLeg": 12,
            "rightLowerLeg": 11,
            "rightFoot": 10,
            "leftUpperArm": 7,
            "leftLowerArm": 6,
            "rightUpperArm": 5,
            "rightLowerArm": 4,
        },
        ["leftHand", "rightHand"],
    ),
    "RaylibRobot/robot.glb": (
        {
            "hips": 38,
            "spine": 32,
            "chest": 31,
            "neck": 2,
            "head": 1,
            "leftUpperLeg": 35,
            "leftLowerLeg": 34,
            "rightUpperLeg": 37,
            "rightLowerLeg": 36,
            "leftShoulder": 16,
            "leftUpperArm": 15,
            "leftLowerArm": 14,
            "rightShoulder": 30,
            "rightUpperArm": 29,
            "rightLowerArm": 28,
        },
        ["leftFoot", "rightFoot", "leftHand", "rightHand"],
    ),
    "Buntective/buntective.glb": (
        {
            "hips": 28,
            "spine": 20,
            "neck": 7,
            "head": 6,
            "leftUpperLeg": 23,
            "leftLowerLeg": 22,
            "leftFoot": 21,
            "rightUpperLeg": 26,
            "rightLowerLeg": 25,
            "rightFoot": 24,
            "leftUpperArm": 12,
            "leftLowerArm": 11,
            "leftHand": 10,
            "rightUpperArm": 17,
            "rightLowerArm": 16,
            "rightHand": 15,
            "leftThumbMetacarpal": 9,
            "rightThumbMetacarpal": 14,
        },
        [],
    ),
}


def need(path: Path) -> Path:
    if not path.is_file():
        pytest.skip(f"{path} is absent (the shared corpus is not beside this checkout)")
    return path


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(cli, list(args))
    return r.exit_code, r.stdout, r.stderr


def split(path: Path) -> tuple[dict, bytes]:
    """(JSON, BIN) of a GLB, read independently of skelcli."""
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n])
    off = 20 + n
    binary = (
        data[off + 8 : off + 8 + struct.unpack_from("<I", data, off)[0]]
        if len(data) > off
        else None
    )
    return doc, binary


def write(tmp_path: Path, name: str, doc: dict, binary: bytes | None) -> Path:
    p = tmp_path / name
    p.write_bytes(glb(doc, binary))
    return p


def real_map(doc: dict) -> dict[str, int]:
    return {
        b: e["node"] for b, e in doc["extensions"]["VRMC_vrm"]["humanoid"]["humanBones"].items()
    }


def to_v0(doc: dict) -> dict:
    """The VRM 0.x form of a 1.0 file: VRM.humanoid.humanBones[] with 0.x thumb names; the avatar
    turned to face −Z (0.x's facing) by a root rotation."""
    d = json.loads(json.dumps(doc))
    bones = real_map(d)
    d["extensions"] = {k: v for k, v in d["extensions"].items() if not k.startswith("VRMC_")}
    d["extensions"]["VRM"] = {
        "specVersion": "0.0",
        "humanoid": {
            "humanBones": [
                {"bone": V1_TO_V0[b], "node": n, "useDefaultValues": True} for b, n in bones.items()
            ]
        },
    }
    d["extensionsUsed"] = [e for e in d.get("extensionsUsed", []) if not e.startswith("VRMC_")] + [
        "VRM"
    ]
    d["nodes"].append(
        {"name": "turn", "rotation": [0.0, 1.0, 0.0, 0.0], "children": d["scenes"][0]["nodes"]}
    )
    d["scenes"][0]["nodes"] = [len(d["nodes"]) - 1]
    return d


def stripped(doc: dict, names: dict[int, str] | None = None) -> dict:
    """The file without any humanoid extension, nodes renamed (``names``: node -> name)."""
    d = json.loads(json.dumps(doc))
    d["extensions"] = {
        k: v for k, v in d.get("extensions", {}).items() if k not in ("VRMC_vrm", "VRM")
    }
    d["extensionsUsed"] = [e for e in d.get("extensionsUsed", []) if e not in ("VRMC_vrm", "VRM")]
    for i, n in (names or {}).items():
        d["nodes"][i]["name"] = n
    return d


def humanoid_json(*args) -> dict:
    code, out, err = run("humanoid", *map(str, args), "--json")
    assert code == 0, err
    return json.loads(out)


def sk7(path: Path, *extra: str) -> list[dict]:
    code, out, err = run(
        "check", str(path), "-f", "json", "--select", "SK7", "--fail-on", "info", *extra
    )
    assert code in (0, 1), err
    return (
        [f for r in json.loads(out)["files"] for f in r["findings"]]
        if out.strip().startswith("{")
        else json.loads(out)
    )


# ------------------------------------------------------------------ humanoid: reading maps
def test_vrm1_map_is_the_files_own():
    doc, _ = split(need(VRM1))
    got = humanoid_json(VRM1)
    assert got["source"] == "VRMC_vrm"
    assert {b: v["node"] for b, v in got["bones"].items()} == real_map(doc)
    assert list(got["bones"]) == [b for b in BONE_NAMES if b in got["bones"]]  # spec order
    assert all(
        v["name"] == doc["nodes"][v["node"]]["name"] and v["confidence"] == 1.0
        for v in got["bones"].values()
    )
    assert got["missing_required"] == []
    joints = {
        j for s in doc.get("skins", []) for j in s["joints"]
    }  # the sample has no skin: no joints
    assert set(got["unmapped_joints"]) == joints - set(real_map(doc).values())


def test_vrm0_map_converts_thumb_names(tmp_path):
    doc, binary = split(need(VRM1))
    p = write(tmp_path, "v0.vrm", to_v0(doc), binary)
    got = humanoid_json(p)
    assert got["source"] == "VRM"
    assert {b: v["node"] for b, v in got["bones"].items()} == real_map(doc)
    # thumbProximal (0.x) is thumbMetacarpal (1.0), thumbIntermediate is thumbProximal
    v0 = {e["bone"]: e["node"] for e in to_v0(doc)["extensions"]["VRM"]["humanoid"]["humanBones"]}
    assert got["bones"]["leftThumbMetacarpal"]["node"] == v0["leftThumbProximal"]
    assert got["bones"]["leftThumbProximal"]["node"] == v0["leftThumbIntermediate"]


def test_vrma_map():
    doc, _ = split(need(VRMA))
    got = humanoid_json(VRMA)
    assert got["source"] == "VRMC_vrm_animation"
    want = {
        b: e["node"]
        for b, e in doc["extensions"]["VRMC_vrm_animation"]["humanoid"]["humanBones"].items()
    }
    assert {b: v["node"] for b, v in got["bones"].items()} == want


def test_table_output_and_o_writes_the_json(tmp_path):
    code, out, _ = run("humanoid", str(need(VRM1)))
    assert code == 0
    lines = out.splitlines()
    assert lines[0].endswith("humanoid map from VRMC_vrm, 53 bones (15/15 required)")
    row = next(line.split() for line in lines if line.split()[:1] == ["leftUpperArm"])
    assert row == ["leftUpperArm", "21", "upper_arm.L", "VRMC_vrm", "1.00"]
    o = tmp_path / "map.json"
    assert run("humanoid", str(VRM1), "-o", str(o))[0] == 0
    assert json.loads(o.read_text()) == humanoid_json(VRM1)


def test_map_file_completes_an_automatic_map(tmp_path):
    doc, binary = split(need(VRM1))
    bare = write(
        tmp_path, "bare.glb", stripped(doc, {i: f"j{i}" for i in range(len(doc["nodes"]))}), binary
    )
    auto = humanoid_json(bare)
    assert auto["source"] == "auto"
    # a map file for what the skeleton alone cannot know: put leftEye on the right eye's node, as a user might
    m = tmp_path / "fix.json"
    m.write_text(json.dumps({"bones": {"leftEye": {"node": 1}, "jaw": {"name": "j2"}}}))
    got = humanoid_json(bare, "--map", m)
    assert got["source"] == "map"
    assert got["bones"]["leftEye"] == {"node": 1, "name": "j1", "confidence": 1.0, "method": "map"}
    assert got["bones"]["jaw"]["node"] == 2
    assert {b: v["node"] for b, v in got["bones"].items() if b not in ("leftEye", "jaw")} == {
        b: v["node"] for b, v in auto["bones"].items() if b not in ("leftEye", "jaw")
    }
    # what -o wrote, --map reads back unchanged
    o = tmp_path / "real.json"
    assert run("humanoid", str(VRM1), "-o", str(o))[0] == 0
    assert {b: v["node"] for b, v in humanoid_json(bare, "--map", o)["bones"].items()} == real_map(
        doc
    )


@pytest.mark.parametrize(
    "content, message",
    [
        ("{", "invalid JSON"),
        ('{"bones": {"wing": 1}}', "'wing' is not a VRM 1.0 humanoid bone"),
        ('{"bones": {"hips": 9999}}', "node 9999 is not a node index"),
        ('{"bones": []}', '"bones" object'),
        ('{"bones": {"hips": {"name": "nope"}}}', "no node named 'nope'"),
    ],
)
def test_bad_map_files_are_one_line_errors(tmp_path, content, message):
    m = tmp_path / "m.json"
    m.write_text(content)
    for cmd in (
        ["humanoid", str(need(VRM1)), "--map", str(m)],
        ["check", str(VRM1), "--map", str(m)],
    ):
        code, _out, err = run(*cmd)
        if cmd[0] == "humanoid":
            assert (
                code == 2
                and err.count("\n") == 1
                and err.startswith("skelcli: error: ")
                and message in err
            ), err
            assert "Traceback" not in err


def test_auto_flag_recovers_the_real_map():
    doc, _ = split(need(VRM1))
    got = humanoid_json(VRM1, "--auto")
    assert got["source"] == "auto"
    assert {b: v["node"] for b, v in got["bones"].items()} == real_map(doc)


# ------------------------------------------------------------------ automatic maps
# CMU's namings name one joint of a hand (no finger chains): renaming only those leaves the
# sample's other finger names beside them, a mix no real rig has (tests/test_bvh_input.py
# checks those namings on real CMU files)
@pytest.mark.parametrize("conv", [c for c in sorted(conventions()) if not c.startswith("cmu")])
def test_renamed_in_each_convention_recovers_every_named_bone(tmp_path, conv):
    doc, binary = split(need(VRM1))
    real = real_map(doc)
    rev = reverse_table(conventions()[conv])
    names = {n: rev[b] for b, n in real.items() if b in rev}
    got = humanoid_json(write(tmp_path, f"{conv}.glb", stripped(doc, names), binary))
    nodes = {b: v["node"] for b, v in got["bones"].items()}
    for b in rev:
        if b in real:
            assert nodes.get(b) == real[b], b
            assert got["bones"][b]["method"] == f"name:{conv}"
    assert nodes == real  # the rest (eyes where a convention has no name) from the shape
    assert got["missing_required"] == []


def test_skeleton_alone_places_every_required_bone_with_lower_confidence(tmp_path):
    doc, binary = split(need(VRM1))
    real = real_map(doc)
    got = humanoid_json(
        write(
            tmp_path,
            "bare.glb",
            stripped(doc, {i: f"j{i}" for i in range(len(doc["nodes"]))}),
            binary,
        )
    )
    assert got["missing_required"] == []
    for b in REQUIRED:
        assert got["bones"][b]["node"] == real[b], b
    assert all(v["confidence"] < 0.85 and v["method"] == "skeleton" for v in got["bones"].values())


@pytest.mark.parametrize("rel", sorted(PRODUCTION))
def test_production_rigs(rel):
    want, missing = PRODUCTION[rel]
    got = humanoid_json(need(PROD / rel))
    assert got["source"] == "auto"
    assert {b: v["node"] for b, v in got["bones"].items()} == want
    assert got["missing_required"] == missing


# ------------------------------------------------------------------ check: quiet on clean files
@pytest.mark.parametrize("path", [VRM1, VRMA])
def test_clean_vrm_files_are_quiet(path):
    assert sk7(need(path)) == []
    assert sk7(path, "--humanoid") == []


def test_vrm0_made_from_the_sample_is_quiet(tmp_path):
    doc, binary = split(need(VRM1))
    assert sk7(write(tmp_path, "v0.vrm", to_v0(doc), binary)) == []
    # the 0.x file facing +Z (not turned) is found: 0.x avatars face -Z
    d = to_v0(doc)
    d["nodes"][-1]["rotation"] = [0.0, 0.0, 0.0, 1.0]
    found = sk7(write(tmp_path, "v0z.vrm", d, binary))
    assert [(f["code"], f["pointer"]) for f in found] == [
        ("SK720", "/extensions/VRM/humanoid/humanBones/" + str(list(real_map(doc)).index("hips")))
    ]


@pytest.mark.parametrize("rel", sorted(PRODUCTION))
def test_production_rigs_give_no_humanoid_warning(rel):
    found = sk7(need(PROD / rel), "--humanoid")
    assert [f for f in found if f["severity"] != "info"] == []
    want_missing = PRODUCTION[rel][1]
    assert [f["code"] for f in found] == (["SK706"] if want_missing else [])
    if want_missing:
        assert all(b in found[0]["message"] for b in want_missing)


def test_config_humanoid_true(tmp_path):
    rig = need(PROD / "GodotPlatformerPlayer/player.glb")
    cfg = tmp_path / "skelcli.toml"
    cfg.write_text("humanoid = true\n")
    assert [f["code"] for f in sk7(rig, "--config", str(cfg))] == ["SK706"]
    assert sk7(rig) == []  # without it, a rig without a map has no humanoid rules
    cfg.write_text("humanoid = 1\n")
    code, _, err = run("check", str(rig), "--config", str(cfg))
    assert code == 2 and "expected true or false" in err


# ------------------------------------------------------------------ check: planted defects
def _turn(q_axis, deg):
    h = math.radians(deg) / 2
    return [*(math.sin(h) * a for a in q_axis), math.cos(h)]


def _plant(tmp_path, name, edit):
    doc, binary = split(need(VRM1))
    edit(doc, real_map(doc))
    return sk7(write(tmp_path, name, doc, binary))


def _bones(doc):
    return doc["extensions"]["VRMC_vrm"]["humanoid"]["humanBones"]


def _turn_round(doc):
    """The whole avatar turned 180° about +Y by a new root node: it faces −Z."""
    doc["nodes"].append(
        {"name": "turn", "rotation": _turn((0, 1, 0), 180), "children": doc["scenes"][0]["nodes"]}
    )
    doc["scenes"][0]["nodes"] = [len(doc["nodes"]) - 1]


def _reparent(doc, child, new_parent):
    for n in doc["nodes"]:
        if child in n.get("children", []):
            n["children"].remove(child)
    doc["nodes"][new_parent].setdefault("children", []).append(child)


PLANTS = {
    "required-unmapped": (lambda d, m: _bones(d).pop("leftUpperLeg"), [("SK706", PTR[:-1])]),
    "two-bones-one-node": (
        lambda d, m: _bones(d).update(rightEye={"node": m["leftEye"]}),
        [("SK704", PTR + "rightEye")],
    ),
    # the hand keeps its local transform under the chest: it moves, so its palm and reach are off too
    "out-of-subtree": (
        lambda d, m: _reparent(d, m["leftHand"], m["chest"]),
        [("SK707", PTR + "leftHand")],
        {"SK725", "SK730"},
    ),
    "negative-scale": (
        lambda d, m: d["nodes"][m["rightLowerLeg"]].update(scale=[1.0, 1.0, -1.0]),
        [("SK709", PTR + "rightLowerLeg")],
    ),
    "a-pose": (
        lambda d, m: d["nodes"][m["leftUpperArm"]].update(rotation=_turn((0, 0, 1), -40)),
        [("SK724", PTR + "leftUpperArm"), ("SK724", PTR + "leftLowerArm")],
    ),
    "facing-minus-z": (lambda d, m: _turn_round(d), [("SK720", PTR + "hips")]),
}


@pytest.mark.parametrize("name", sorted(PLANTS))
def test_planted_defect_found_at_its_bone(tmp_path, name):
    edit, want, *extras = PLANTS[name]
    found = _plant(tmp_path, f"{name}.vrm", edit)
    got = [(f["code"], f["pointer"]) for f in found if f["severity"] != "info"]
    for w in want:
        assert w in got, (w, found)
    assert {c for c, _ in got} - {c for c, _ in want} <= (extras[0] if extras else set()), found


def test_registry_limits_are_the_tpose_defaults():
    """One number per threshold: the registry's limits (what --tolerance and `thresholds`
    replace) are tpose.py's defaults, which the pure measures use."""
    from skelcli.model.humanoid import tpose
    from skelcli.rules import BY_CODE

    want = {
        "SK720": tpose.FACING_TOLERANCE_DEG,
        "SK721": tpose.GROUND_TOLERANCE,
        "SK722": tpose.LEG_TOLERANCE_DEG,
        "SK723": tpose.TORSO_TOLERANCE_DEG,
        "SK724": tpose.ARM_TOLERANCE_DEG,
        "SK725": tpose.PALM_TOLERANCE_DEG,
        "SK731": tpose.MIRROR_TOLERANCE,
        "SK730": 0.05,
    }
    assert {c: BY_CODE[c].limit for c in want} == want
    for c, v in want.items():  # and the registry's text states the same number
        shown = (
            f"{v * 100:g} %"
            if c == "SK730"
            else f"{v:.0e}".replace("e-0", "e-")
            if v < 1e-3
            else f"{v:g}"
        )
        assert shown in BY_CODE[c].threshold, (c, shown, BY_CODE[c].threshold)


def test_a_threshold_in_the_configuration_accepts_an_a_pose(tmp_path):
    """The 40° A-pose is SK724 at the default 5°; `thresholds = {SK724 = 45}` accepts it, 39 does not."""
    from skelcli.commands.check.findings import Options
    from skelcli.commands.check.lint import lint_file

    doc, binary = split(need(VRM1))
    m = real_map(doc)
    doc["nodes"][m["leftUpperArm"]].update(rotation=_turn((0, 0, 1), -40))
    p = write(tmp_path, "a.vrm", doc, binary)
    arms = lambda o: [f for f in lint_file(str(p), o) if f.code == "SK724"]  # noqa: E731
    assert {f.pointer for f in arms(None)} == {PTR + "leftUpperArm", PTR + "leftLowerArm"}
    assert arms(Options(thresholds={"SK724": 45.0})) == []
    assert len(arms(Options(thresholds={"SK724": 39.0}))) == 2


def test_one_leg_longer(tmp_path):
    def longer(d, m):
        n = d["nodes"][m["leftLowerLeg"]]
        n["translation"] = [x * 1.25 for x in n.get("translation", [0, 0, 0])]

    found = [f for f in _plant(tmp_path, "leg.vrm", longer) if f["severity"] != "info"]
    assert [(f["code"], f["pointer"]) for f in found] == [("SK730", PTR + "leftUpperLeg")]
    assert found[0]["magnitude"] > 0.01  # the left foot is centimetres further from the hips


def test_bad_map_entries_are_findings_with_pointers(tmp_path):
    def bad(d, m):
        _bones(d)["tail"] = {"node": 0}
        _bones(d)["jaw"] = {"node": 10**6}
        _bones(d)["rightToes"] = "x"

    found = _plant(tmp_path, "bad.vrm", bad)
    assert {(f["code"], f["pointer"]) for f in found} == {
        ("SK701", PTR + "tail"),
        ("SK702", PTR + "jaw/node"),
        ("SK705", PTR + "rightToes"),
    }


# ------------------------------------------------------------------ diff and info
def test_diff_through_humanoid_maps(tmp_path):
    doc, binary = split(need(VRM1))
    real = real_map(doc)
    rev = reverse_table(conventions()["mixamo"])
    mixamo = write(
        tmp_path,
        "mixamo.glb",
        stripped(doc, {n: rev.get(b, f"x{n}") for b, n in real.items()}),
        binary,
    )
    code, out, _ = run("diff", str(VRM1), str(mixamo), "--json")
    assert code == 1 and json.loads(out)["verdict"] == "incompatible"  # by name: nothing matches
    code, out, _ = run("diff", str(VRM1), str(mixamo), "--humanoid", "--json")
    rep = json.loads(out)
    assert code == 0 and rep["verdict"] == "identical", out
    assert rep["humanoid"] == {"a": "VRMC_vrm", "b": "auto", "only_a": [], "only_b": []}
    assert [j["name"] for j in rep["joints"]][:2] == ["hips", "spine"] and len(
        rep["joints"]
    ) == len(real)
    # both files with a map: matched bone by bone without asking; bones only one side has are named
    d = json.loads(json.dumps(doc))
    del _bones(d)["leftToes"]
    fewer = write(tmp_path, "fewer.vrm", d, binary)
    code, out, _ = run("diff", str(VRM1), str(fewer), "--json")
    rep = json.loads(out)
    assert rep["humanoid"]["only_a"] == ["leftToes"] and rep["verdict"] == "incompatible"
    code, out, _ = run("diff", str(VRM1), str(fewer))
    assert "joints matched through the humanoid maps" in out
    assert next(line for line in out.splitlines() if "leftToes" in line).endswith(
        "leftToes  [missing in B]"
    )


def test_diff_through_maps_sees_a_changed_bone(tmp_path):
    doc, binary = split(need(VRM1))
    d = json.loads(json.dumps(doc))
    n = d["nodes"][real_map(doc)["leftLowerArm"]]
    n["translation"] = [x * 1.1 for x in n["translation"]]
    _code, out, _ = run("diff", str(VRM1), str(write(tmp_path, "b.vrm", d, binary)), "--json")
    rep = json.loads(out)
    assert rep["verdict"] == "same topology, different rest pose"
    assert [j["name"] for j in rep["joints"] if j["rest"]] == ["leftLowerArm"]


def test_info_shows_source_and_coverage():
    doc, _ = split(need(VRM1))
    _code, out, _ = run("info", str(VRM1), "--json")
    h = json.loads(out)["humanoid"]
    real = real_map(doc)
    assert h == {
        "source": "VRMC_vrm",
        "bones": len(real),
        "of": 55,
        "required": sum(b in REQUIRED for b in real),
        "required_of": 15,
        "missing_required": [],
        "problems": 0,
    }
    _code, out, _ = run("info", str(VRM1))
    assert "humanoid map: VRMC_vrm, 15/15 required bones, 53/55 in all" in out
    assert (
        json.loads(run("info", str(need(PROD / "RaylibRobot/robot.glb")), "--json")[1])["humanoid"]
        is None
    )


def test_no_joint_mapped_is_no_humanoid():
    """A file none of whose joints maps to a bone (two joints named A and B) is not a humanoid:
    said in one line, exit 1; --json says false, with the reason and no bones."""
    model = str(ROOT / "fixtures" / "gen" / "accessors.glb")
    code, out, _ = run("humanoid", model)
    assert (
        code == 1
        and out == f"{model}: not a humanoid: no joint could be mapped to a humanoid bone\n"
    )
    code, out, _ = run("humanoid", "--json", model)
    doc = json.loads(out)
    assert code == 1 and doc["humanoid"] is False and doc["bones"] == {}
    assert doc["reason"] == "no joint could be mapped to a humanoid bone"
