"""skelcli check: the rule catalogue, one fixture per rule, silence on clean real models,
and defects planted into real models."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import CORPUS, REPO, need_shared
from crash import finding_crashes

from skelcli.commands.check import lint as lint_mod
from skelcli.commands.check.lint import lint_file
from skelcli.rules import BY_CODE, RULES, SEVERITIES, markdown_table, resolve_selectors

LINT = REPO / "fixtures" / "lint"
EXPECTED = json.loads((LINT / "expected.json").read_text())
NO_FIXTURE = {
    "SK001",  # internal-error: tested by breaking a family on purpose
    "SK003",  # data-not-decoded: needs DracoPy blocked (tests/test_compressed.py)
    # motion rules: planted copies of real clips, with clip contracts (tests/test_motion_rules.py)
    *("SK801", "SK802", "SK803", "SK804", "SK805", "SK806"),
}


def codes(path) -> set[str]:
    """The codes found; a crash finding (SK001, SK000 'check failed:') fails the test."""
    found = lint_file(str(path))
    assert not finding_crashes(found), finding_crashes(found)
    return {f.code for f in found}


# ------------------------------------------------------------------ catalogue
def test_catalogue_is_consistent():
    assert len({r.code for r in RULES}) == len(RULES)
    assert len({r.name for r in RULES}) == len(RULES)
    for r in RULES:
        assert re.fullmatch(r"SK\d{3}", r.code), r.code
        assert re.fullmatch(r"[a-z0-9]+(-[a-z0-9]+)*", r.name), r.name
        assert r.severity in SEVERITIES
        assert r.gltf_validator is None or re.fullmatch(r"[A-Z0-9_]+", r.gltf_validator)
        assert r.description and r.message


def test_issue_validator_codes_are_all_carried():
    named = [
        "NODE_MATRIX_NON_TRS",
        "ROTATION_NON_UNIT",
        "ACCESSOR_INVALID_IBM",
        "ACCESSOR_ANIMATION_SAMPLER_OUTPUT_NON_NORMALIZED_QUATERNION",
        "ANIMATION_CHANNEL_TARGET_NODE_MATRIX",
        "ANIMATION_DUPLICATE_TARGETS",
        "ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT",
        "ANIMATION_SAMPLER_INPUT_ACCESSOR_TOO_FEW_ELEMENTS",
        "ACCESSOR_ANIMATION_INPUT_NEGATIVE",
        "ACCESSOR_ANIMATION_INPUT_NON_INCREASING",
        "NODE_LOOP",
        "NODE_PARENT_OVERRIDE",
        "SCENE_NON_ROOT_NODE",
        "NODE_MATRIX_TRS",
        "UNRESOLVED_REFERENCE",
        "SKIN_NO_COMMON_ROOT",
        "SKIN_SKELETON_INVALID",
        "NODE_SKIN_NO_SCENE",
        "INVALID_IBM_ACCESSOR_COUNT",
        "SKIN_IBM_INVALID_FORMAT",
        "SKIN_IBM_ACCESSOR_WITH_BYTESTRIDE",
        "NODE_SKINNED_MESH_LOCAL_TRANSFORMS",
        "NODE_SKINNED_MESH_PARENT_TRANSFORMS",
        "NODE_SKINNED_MESH_NON_ROOT",
        "NODE_SKIN_WITH_NON_SKINNED_MESH",
        "NODE_SKINNED_MESH_WITHOUT_SKIN",
        "ANIMATION_CHANNEL_TARGET_NODE_SKIN",
        "ACCESSOR_JOINTS_INDEX_OOB",
        "ACCESSOR_JOINTS_INDEX_DUPLICATE",
        "ACCESSOR_WEIGHTS_NON_NORMALIZED",
        "ACCESSOR_WEIGHTS_NEGATIVE",
    ]
    assert set(named) <= {r.gltf_validator for r in RULES}


def test_selectors():
    assert resolve_selectors(["SK1"], "x") == {r.code for r in RULES if r.code.startswith("SK1")}
    assert resolve_selectors(["node-loop", "SK305"], "x") == {"SK103", "SK305"}
    assert resolve_selectors(["ALL"], "x") == set(BY_CODE)
    with pytest.raises(ValueError, match="SK9"):
        resolve_selectors(["SK9"], "x")


def test_docs_rule_table_is_generated():
    page = (REPO / "docs" / "rules.md").read_text(encoding="utf-8")
    assert markdown_table() in page, (
        "docs/rules.md: the rule table is stale: paste `skelcli rules --format markdown`"
    )


# ------------------------------------------------------------------ fixtures
def test_every_rule_has_a_fixture():
    covered = {e["rule"] for e in EXPECTED.values() if e["rule"]}
    assert covered | NO_FIXTURE == set(BY_CODE)


def test_clean_fixture_is_silent():
    assert lint_file(str(LINT / "clean.gltf")) == []


@pytest.mark.parametrize("name", sorted(k for k, v in EXPECTED.items() if v["rule"]))
def test_rule_fires_on_its_fixture_only(name):
    exp = EXPECTED[name]
    found = lint_file(str(LINT / name))
    got = {f.code for f in found}
    assert exp["rule"] in got, f"{exp['rule']} did not fire on {name}: {found}"
    assert got <= {exp["rule"], *exp["extras"]}, f"unexpected rules on {name}: {found}"
    for f in found:
        rule = BY_CODE[f.code]
        assert f.severity == rule.severity and f.gltf_validator == rule.gltf_validator
        assert f.pointer == "" or f.pointer.startswith("/")


def test_fixture_builder_is_reproducible(tmp_path, monkeypatch):
    import importlib.util

    spec = importlib.util.spec_from_file_location("lint_build", LINT / "build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(mod, "HERE", tmp_path)
    mod.build()
    for p in sorted(tmp_path.iterdir()):
        assert p.read_text() == (LINT / p.name).read_text(), (
            f"{p.name} differs: rerun fixtures/lint/build.py"
        )


def test_broken_family_is_reported_and_others_still_run(monkeypatch):
    def boom(ctx):
        raise ZeroDivisionError("boom")

    fams = tuple((n, boom if n == "local-frames" else f) for n, f in lint_mod.FAMILIES)
    monkeypatch.setattr(lint_mod, "FAMILIES", fams)
    found = lint_file(str(LINT / "SK305.gltf"))
    assert {f.code for f in found} == {"SK001", "SK305"}
    assert "local-frames" in next(f.message for f in found if f.code == "SK001")


def test_messages_name_node_index_and_name():
    f = next(f for f in lint_file(str(LINT / "SK204.gltf")) if f.code == "SK204")
    assert f.pointer == "/nodes/2/scale" and "node 2 'mid'" in f.message
    f = next(f for f in lint_file(str(LINT / "SK308.gltf")) if f.code == "SK308")
    assert f.pointer == "/skins/0/joints/3"


# ------------------------------------------------------------------ real models
REAL = {  # the findings each clean-or-known real model gives, and why
    "03_all_animations": "",
    "Animation_Node_03": "",
    "Animation_Node_05": "",
    "Animation_SamplerType_01": "",
    "Animation_Skin_03": "",
    "BoxAnimated": "",
    "03_skinned_cylinder": "SK305",  # README: rest pose != bind pose
    "Animation_Skin_08": "SK305",  # README: rest pose != bind pose
    "Animation_SkinType_01": "SK305",
    "Animation_Skin_07": "SK305 SK506",
    "Animation_Skin_09": "SK305",
    "Animation_Skin_11": "SK305",  # Asset Generator rigs are posed away from their bind pose at rest
    "Animation_Skin_02": "SK305 SK401 SK402 SK403",  # README: ignored mesh-node + parent rotations
    "Animation_Skin_06": "SK305 SK306",  # README: joints are two separate roots
    "Fox": "SK315 SK403",  # b_Root_00 sits on _rootJoint; skinned node under 'root'
    "RiggedFigure": "SK402 SK403",
    "RiggedSimple": "SK313 SK402 SK403",  # mesh under a matrix root
    "SimpleSkin": "SK313 SK315 SK506",  # SK506: joint 1 listed with weight 0
    "assimp_simple_skin": "SK305 SK313 SK315 SK506",  # unnamed, coincident joints
    "assimp_quad_skin": "SK203 SK401 SK403 SK505",  # scale 100 Armature, 12 influences
}


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_models(name):
    need_shared()
    path = CORPUS / name / f"{name}.gltf"
    assert codes(path) == set(REAL[name].split())


def test_real_models_have_no_errors_but_the_known_one():
    need_shared()
    for p in sorted(CORPUS.glob("*/*.gltf")):
        errs = [f for f in lint_file(str(p)) if f.severity == "error"]
        assert not errs or (
            p.stem == "Animation_Skin_06" and {f.code for f in errs} == {"SK306"}
        ), (p, errs)


# ------------------------------------------------------------------ planted defects
def _plant(tmp_path: Path, name: str, fn) -> set[str]:
    need_shared()
    src = CORPUS / name / f"{name}.gltf"
    doc = json.loads(src.read_text())
    fn(doc)
    out = tmp_path / f"{name}.gltf"
    out.write_text(json.dumps(doc))
    return codes(out)


def _fox_joint(doc, name):
    return next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == name)


PLANTS = {
    "SK103": lambda d: (
        d["nodes"][_fox_joint(d, "b_Tail03_014")]
        .setdefault("children", [])
        .append(_fox_joint(d, "b_Tail01_012"))
    ),
    "SK104": lambda d: (
        d["nodes"][_fox_joint(d, "b_Neck_04")]
        .setdefault("children", [])
        .append(_fox_joint(d, "b_Tail01_012"))
    ),
    "SK206": lambda d: d["nodes"][_fox_joint(d, "b_Spine01_02")].__setitem__(
        "rotation", [0, 0, 0.5, 0.5]
    ),
    "SK204": lambda d: d["nodes"][_fox_joint(d, "b_Spine01_02")].__setitem__("scale", [1, 1.5, 1]),
    "SK212": lambda d: d["nodes"][_fox_joint(d, "b_Hip_01")].__setitem__("scale", [1, 1, -1]),
    "SK101": lambda d: d["skins"][0]["joints"].__setitem__(3, 999),
    "SK306": lambda d: d["skins"][0]["joints"].__setitem__(3, 999),
    "SK307": lambda d: d["skins"][0].__setitem__("skeleton", _fox_joint(d, "b_Tail03_014")),
    "SK308": lambda d: d["skins"][0]["joints"].__setitem__(3, d["skins"][0]["joints"][5]),
    "SK314": lambda d: d["nodes"][_fox_joint(d, "b_Neck_04")].__setitem__("name", "b_Head_05"),
    "SK605": lambda d: d["animations"][0]["channels"].append(
        copy.deepcopy(d["animations"][0]["channels"][0])
    ),
    "SK604": lambda d: d["nodes"][d["animations"][0]["channels"][0]["target"]["node"]].__setitem__(
        "matrix", np.eye(4).reshape(-1).tolist()
    ),
    "SK309": lambda d: (
        d.__setitem__("scenes", [{"nodes": [0]}, {"nodes": [1]}])
        or d["nodes"][0].__setitem__("children", [c for c in d["nodes"][0]["children"] if c != 1])
    ),
}


@pytest.mark.parametrize("code", sorted(PLANTS))
def test_planted_defect_in_fox(tmp_path, code):
    got = _plant(tmp_path, "Fox", PLANTS[code])
    assert code in got, got


def test_planted_ibm_offset_is_a_bind_pose_mismatch(tmp_path):
    need_shared()
    from skelcli.commands.check.lint import lint_file as lf

    src = CORPUS / "RiggedFigure" / "RiggedFigure.gltf"
    # shift one joint's rest translation: the IBMs no longer match the rest pose
    doc = json.loads(src.read_text())
    j = doc["skins"][0]["joints"][5]
    t = doc["nodes"][j].get("translation", [0, 0, 0])
    doc["nodes"][j]["translation"] = [t[0] + 0.3, t[1], t[2]]
    out = tmp_path / "RiggedFigure.gltf"
    out.write_text(json.dumps(doc))
    found = lf(str(out))
    assert not finding_crashes(found), finding_crashes(found)
    f = [x for x in found if x.code == "SK305"]
    assert f and "deforms" in f[0].message


# ------------------------------------------------------------------ planted binary defects
def _patch(tmp_path: Path, name: str, acc_of, fn) -> set[str]:
    """Edit the decoded data of one accessor of a real model (data: URI buffers) in place."""
    import base64

    need_shared()
    doc = json.loads((CORPUS / name / f"{name}.gltf").read_text())
    a = acc_of(doc)
    acc = doc["accessors"][a]
    view = doc["bufferViews"][acc["bufferView"]]
    buf = doc["buffers"][view["buffer"]]
    head, data = buf["uri"].split(",", 1)
    raw = bytearray(base64.b64decode(data))
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc["type"]]
    dtype = {5126: "<f4", 5121: "u1", 5123: "<u2"}[acc["componentType"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    n = acc["count"] * width
    assert view.get("byteStride") in (None, np.dtype(dtype).itemsize * width)
    arr = np.frombuffer(raw, dtype=dtype, count=n, offset=start).reshape(acc["count"], width).copy()
    fn(arr)
    raw[start : start + arr.nbytes] = arr.tobytes()
    buf["uri"] = head + "," + base64.b64encode(bytes(raw)).decode()
    out = tmp_path / f"{name}.gltf"
    out.write_text(json.dumps(doc))
    return codes(out)


def _rot_sampler(doc, what="output"):
    anim = doc["animations"][0]
    ch = next(c for c in anim["channels"] if c["target"]["path"] == "rotation")
    return anim["samplers"][ch["sampler"]][what]


def _first_prim_attr(doc, name):
    return doc["meshes"][0]["primitives"][0]["attributes"][name]


BINARY = {
    "SK601": (_rot_sampler, lambda a: a.__setitem__(2, a[2] * 1.5)),
    "SK608": (_rot_sampler, lambda a: a.__setitem__(slice(3, None), -a[3:])),
    "SK602": (lambda d: _rot_sampler(d, "input"), lambda a: a.__setitem__(0, -0.5)),
    "SK603": (lambda d: _rot_sampler(d, "input"), lambda a: a.__setitem__(2, a[1])),
    "SK301": (lambda d: d["skins"][0]["inverseBindMatrices"], lambda a: a.__setitem__((4, 3), 0.5)),
    "SK305": (
        lambda d: d["skins"][0]["inverseBindMatrices"],
        lambda a: a.__setitem__((4, 12), a[4, 12] + 3),
    ),
    "SK503": (lambda d: _first_prim_attr(d, "WEIGHTS_0"), lambda a: a.__setitem__(10, a[10] * 0.5)),
    "SK504": (
        lambda d: _first_prim_attr(d, "WEIGHTS_0"),
        lambda a: a.__setitem__((10, 0), -a[10, 0]),
    ),
    "SK501": (lambda d: _first_prim_attr(d, "JOINTS_0"), lambda a: a.__setitem__((10, 0), 200)),
}


@pytest.mark.parametrize("code", sorted(BINARY))
def test_planted_binary_defect_in_fox(tmp_path, code):
    acc_of, fn = BINARY[code]
    got = _patch(tmp_path, "Fox", acc_of, fn)
    assert code in got, got
    assert got - {code} <= {"SK315", "SK403", "SK503", "SK305"}, got


def _lint_rig(tmp_path, name: str, mutate) -> dict[str, list]:
    """fixtures/lint's clean rig, mutated (``mutate(rig, build module)``), linted: code -> findings."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("lint_build", LINT / "build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    r = mod.Rig()
    mutate(r, mod)
    p = tmp_path / f"{name}.gltf"
    p.write_text(json.dumps(r.finish()))
    out: dict[str, list] = {}
    for f in lint_file(str(p)):
        out.setdefault(f.code, []).append(f)
    return out


def test_ignored_mesh_transforms_are_loud_only_when_they_explain_the_mismatch(tmp_path):
    """SK401/SK402 (transforms skinning ignores). The rig (joints at y = 0, 1, 2; the mesh's
    three vertices weighted to all of them) under a 'holder' translated by (0, 0, 1):
    - IBMs bound on the rest pose: no SK305, SK402 info;
    - IBMs bound 1 unit off along -z (IBM = world⁻¹ · T(0, 0, 1)⁻¹): SK305 (every vertex 1 unit
      off as the spec skins it), and the holder's ignored T(0, 0, 1) put back brings them to 0:
      SK402 a warning, its message giving both numbers;
    - a 1-unit bind offset along -y instead: SK305, but the holder's transform does not
      explain it (applying it gives √2 = 1.41 units): SK402 stays info."""
    holder = lambda r, m: m.insert_above(r, 0, name="holder", translation=[0.0, 0.0, 1.0])  # noqa: E731

    def offset(t):
        def mutate(r, m):
            holder(r, m)
            shift = np.eye(4)
            shift[:3, 3] = t
            r.ibm_override = lambda ibm: (ibm @ np.linalg.inv(shift), {})

        return mutate

    quiet = _lint_rig(tmp_path, "quiet", holder)
    assert "SK305" not in quiet and quiet["SK402"][0].severity == "info"
    loud = _lint_rig(tmp_path, "loud", offset([0.0, 0.0, 1.0]))
    assert "SK305" in loud and [f.severity for f in loud["SK402"]] == ["warning"]
    msg = loud["SK402"][0].message
    assert "1 units off its bind pose as the spec skins it, 0 with" in msg, msg
    assert "SK305" not in msg  # no finding is cited: the report may not hold it
    other = _lint_rig(tmp_path, "other", offset([0.0, -1.0, 0.0]))
    assert "SK305" in other and other["SK402"][0].severity == "info"


def test_skinned_nodes_under_one_ancestor_are_one_sk402(tmp_path):
    """Three skinned nodes under one transformed node: one SK402 at the first, naming the others
    (the validator's NODE_SKINNED_MESH_PARENT_TRANSFORMS is per node; the fix is the ancestor's)."""

    def mutate(r, m):
        h = m.insert_above(r, 0, name="holder", translation=[0.0, 0.0, 1.0])
        for k in (1, 2):
            n = m.add_node(r, name=f"body{k}", mesh=0, skin=0)
            r.json["nodes"][h]["children"].append(n)

    got = _lint_rig(tmp_path, "three", mutate)
    assert len(got["SK402"]) == 1 and len(got["SK403"]) == 3
    f = got["SK402"][0]
    assert f.pointer == "/nodes/0"
    assert "(as 2 more skinned nodes: node 5 'body1', node 6 'body2')" in f.message


def test_mirrored_prop_is_info_mirrored_skeleton_a_warning(tmp_path):
    """SK205: a scale of (-1, -1, -1) on a node with no skin below it is valid and harmless
    (info); the fixture's mirror above the skinned mesh is a warning, as on a joint."""
    prop = _lint_rig(
        tmp_path, "prop", lambda r, m: m.add_node(r, name="prop", scale=[-1.0, -1.0, -1.0])
    )
    (f,) = prop["SK205"]
    assert f.severity == "info" and f.message.endswith("(no skin below it)")
    assert f.message.startswith("node 4 'prop' local frame is mirrored (determinant -1)")
    joint = _lint_rig(
        tmp_path, "joint", lambda r, m: r.json["nodes"][3].update(scale=[-1.0, 1.0, 1.0])
    )
    assert [x.severity for x in joint["SK205"]] == ["warning"]
    (g,) = (x for x in lint_file(str(LINT / "SK205.gltf")) if x.code == "SK205")
    assert g.severity == "warning"


def test_every_validator_code_exists():
    """Each rule's glTF-Validator code is one of the validator's issue codes (its ISSUES.md,
    copied with its source into tests/data)."""
    text = (REPO / "tests" / "data" / "gltf_validator_codes.txt").read_text()
    known = {ln.strip() for ln in text.splitlines() if ln.strip() and not ln.startswith("#")}
    assert len(known) > 150
    mapped = {r.gltf_validator for r in RULES if r.gltf_validator}
    assert mapped <= known, mapped - known
    assert {
        "ANIMATION_SAMPLER_ACCESSOR_WITH_BYTESTRIDE",
        "ACCESSOR_JOINTS_USED_ZERO_WEIGHT",
    } <= mapped
