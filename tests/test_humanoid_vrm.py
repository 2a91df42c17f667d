"""read_map on VRM 1.0, VRM 0.x and VRM Animation JSON, good and bad."""

from __future__ import annotations

import copy

from hypothesis import given, settings
from hypothesis import strategies as st

from skelcli.model.humanoid.bones import BONE_NAMES
from skelcli.model.humanoid.vrm import (
    BAD_NODE,
    BAD_TYPE,
    DUPLICATE_BONE,
    IGNORED_SOURCE,
    MISSING_HUMANOID,
    SHARED_NODE,
    SOURCES,
    UNDECLARED,
    UNKNOWN_BONE,
    HumanoidMap,
    escape,
    read_map,
)


def _doc(ext: str, humanoid, nodes: int = 10) -> dict:
    return {
        "asset": {"version": "2.0"},
        "nodes": [{} for _ in range(nodes)],
        "extensionsUsed": [ext],
        "extensions": {ext: {"humanoid": humanoid}},
    }


V1 = {
    "humanBones": {
        "hips": {"node": 0},
        "spine": {"node": 1},
        "leftThumbMetacarpal": {"node": 2},
        "leftThumbProximal": {"node": 3},
        "leftThumbDistal": {"node": 4},
    }
}
V0 = {
    "humanBones": [
        {"bone": "hips", "node": 0},
        {"bone": "spine", "node": 1},
        {"bone": "leftThumbProximal", "node": 2, "useDefaultValues": True},
        {"bone": "leftThumbIntermediate", "node": 3},
        {"bone": "leftThumbDistal", "node": 4},
    ]
}
EXPECTED = {
    "hips": 0,
    "spine": 1,
    "leftThumbMetacarpal": 2,
    "leftThumbProximal": 3,
    "leftThumbDistal": 4,
}


def test_vrm1():
    m = read_map(_doc("VRMC_vrm", V1))
    assert m.source == "VRMC_vrm" and m.bones == EXPECTED and m.problems == []
    assert (
        m.pointers["leftThumbProximal"]
        == "/extensions/VRMC_vrm/humanoid/humanBones/leftThumbProximal"
    )
    assert m.node_bones[2] == "leftThumbMetacarpal"


def test_vrm0_thumbs_renamed_and_array_pointers():
    m = read_map(_doc("VRM", V0))
    assert m.source == "VRM" and m.bones == EXPECTED and m.problems == []
    assert m.pointers["leftThumbMetacarpal"] == "/extensions/VRM/humanoid/humanBones/2"
    assert m.pointers["leftThumbProximal"] == "/extensions/VRM/humanoid/humanBones/3"


def test_vrma():
    m = read_map(_doc("VRMC_vrm_animation", V1))
    assert m.source == "VRMC_vrm_animation" and m.bones == EXPECTED and m.problems == []


def test_vrmc_vrm_wins_over_vrm_like_three_vrm():
    doc = _doc("VRMC_vrm", V1)
    doc["extensions"]["VRM"] = {"humanoid": V0}
    doc["extensionsUsed"].append("VRM")
    m = read_map(doc)
    assert m.source == "VRMC_vrm"
    assert [(p.kind, p.pointer) for p in m.problems] == [
        (IGNORED_SOURCE, "/extensions/VRM/humanoid")
    ]
    assert SOURCES.index("VRM") < SOURCES.index("VRMC_vrm_animation")


def test_no_humanoid():
    assert read_map({}) is None
    assert read_map({"extensions": {"KHR_materials_unlit": {}}}) is None
    assert read_map([]) is None and read_map({"extensions": []}) is None
    m = read_map(
        {"extensions": {"VRMC_vrm": {"specVersion": "1.0"}}, "extensionsUsed": ["VRMC_vrm"]}
    )
    assert m.bones == {} and [p.kind for p in m.problems] == [MISSING_HUMANOID]


def test_extension_without_humanoid_falls_back_like_three_vrm():
    doc = _doc("VRM", V0)
    doc["extensions"]["VRMC_vrm"] = {"specVersion": "1.0"}
    assert read_map(doc).source == "VRM"


def test_undeclared_extension():
    doc = _doc("VRMC_vrm", V1)
    del doc["extensionsUsed"]
    m = read_map(doc)
    assert m.bones == EXPECTED and [(p.kind, p.pointer) for p in m.problems] == [
        (UNDECLARED, "/extensionsUsed")
    ]


def kinds(m: HumanoidMap) -> list[tuple[str, str]]:
    return [(p.kind, p.pointer.rsplit("/humanBones", 1)[-1]) for p in m.problems]


def test_v1_bad_entries():
    bones = {
        "hips": {"node": 0},
        "leftThumbIntermediate": {"node": 1},
        "Hips": {"node": 2},
        "spine": {"node": 1.0},
        "chest": {"node": True},
        "neck": {"node": 10},
        "head": {"node": -1},
        "leftEye": {},
        "rightEye": 5,
        "jaw": {"node": 0},
        "a/b~c": {"node": 3},
    }
    m = read_map(_doc("VRMC_vrm", {"humanBones": bones}))
    assert m.bones == {"hips": 0, "jaw": 0}
    assert kinds(m) == [
        (UNKNOWN_BONE, "/leftThumbIntermediate"),
        (UNKNOWN_BONE, "/Hips"),
        (BAD_NODE, "/spine/node"),
        (BAD_NODE, "/chest/node"),
        (BAD_NODE, "/neck/node"),
        (BAD_NODE, "/head/node"),
        (BAD_NODE, "/leftEye/node"),
        (BAD_TYPE, "/rightEye"),
        (UNKNOWN_BONE, "/a~1b~0c"),
        (SHARED_NODE, "/jaw"),
    ]
    hint = m.problems[0].params
    assert hint == {"bone": "leftThumbIntermediate", "hint": "leftThumbProximal"}
    reasons = [p.params["reason"] for p in m.problems if p.kind == BAD_NODE]
    assert reasons == ["not-integer", "not-integer", "out-of-range", "out-of-range", "missing"]
    assert m.problems[-1].params == {"node": 0, "bone": "jaw", "other": "hips"}


def test_v0_bad_entries():
    bones = [
        {"bone": "hips", "node": 0},
        {"bone": "hips", "node": 1},
        {"bone": "leftThumbMetacarpal", "node": 2},
        {"node": 3},
        {"bone": 7, "node": 3},
        "spine",
        {"bone": "spine", "node": "4"},
        {"bone": "chest", "node": 0},
    ]
    m = read_map(_doc("VRM", {"humanBones": bones}))
    assert m.bones == {"hips": 0, "chest": 0}
    assert kinds(m) == [
        (DUPLICATE_BONE, "/1"),
        (UNKNOWN_BONE, "/2/bone"),
        (BAD_TYPE, "/3/bone"),
        (BAD_TYPE, "/4/bone"),
        (BAD_TYPE, "/5"),
        (BAD_NODE, "/6/node"),
        (SHARED_NODE, "/7"),
    ]
    assert m.problems[0].params["first"] == "/extensions/VRM/humanoid/humanBones/0"


def test_wrong_container_types():
    for ext, humanoid, expected in [
        ("VRMC_vrm", [], "/extensions/VRMC_vrm/humanoid"),
        ("VRMC_vrm", {"humanBones": []}, "/extensions/VRMC_vrm/humanoid/humanBones"),
        ("VRMC_vrm", {}, "/extensions/VRMC_vrm/humanoid/humanBones"),
        ("VRM", {"humanBones": {}}, "/extensions/VRM/humanoid/humanBones"),
        (
            "VRMC_vrm_animation",
            {"humanBones": None},
            "/extensions/VRMC_vrm_animation/humanoid/humanBones",
        ),
    ]:
        m = read_map(_doc(ext, humanoid))
        assert m.bones == {} and [(p.kind, p.pointer) for p in m.problems] == [(BAD_TYPE, expected)]
    m = read_map({"extensions": {"VRMC_vrm": "x"}, "extensionsUsed": ["VRMC_vrm"]})
    assert m.source == "VRMC_vrm" and [p.kind for p in m.problems] == [BAD_TYPE]


def test_nodes_missing_means_every_node_out_of_range():
    doc = _doc("VRMC_vrm", V1)
    doc["nodes"] = {"0": {}}
    m = read_map(doc)
    assert m.bones == {} and {p.params["reason"] for p in m.problems} == {"out-of-range"}


def test_escape():
    assert escape("a/b~c") == "a~1b~0c"


def test_input_not_mutated():
    doc = _doc("VRM", V0)
    before = copy.deepcopy(doc)
    read_map(doc)
    assert doc == before


_scalars = (
    st.none()
    | st.booleans()
    | st.integers(-3, 12)
    | st.floats(allow_nan=True)
    | st.text(max_size=4)
    | st.sampled_from((*BONE_NAMES, "leftThumbIntermediate", "node", "bone"))
)
_json = st.recursive(
    _scalars,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from((*BONE_NAMES[:6], "node", "bone", "humanBones", "x"))
            | st.text(max_size=3),
            inner,
            max_size=4,
        )
    ),
    max_leaves=20,
)
_entry_v1 = st.dictionaries(
    st.sampled_from(BONE_NAMES) | st.text(max_size=3),
    st.fixed_dictionaries({"node": _json}) | _json,
    max_size=6,
)
_entry_v0 = st.lists(
    st.fixed_dictionaries({"bone": st.sampled_from(BONE_NAMES) | _json, "node": _json}) | _json,
    max_size=6,
)
_humanoid = st.fixed_dictionaries({"humanBones": _entry_v1 | _entry_v0 | _json}) | _json
_doc_st = st.fixed_dictionaries(
    {
        "nodes": st.lists(st.just({}), max_size=8) | _json,
        "extensionsUsed": st.lists(st.sampled_from(SOURCES), max_size=3) | _json,
        "extensions": st.dictionaries(
            st.sampled_from(SOURCES) | st.text(max_size=3),
            st.fixed_dictionaries({"humanoid": _humanoid}) | _json,
            max_size=3,
        )
        | _json,
    }
)


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(st.one_of(_doc_st, _json))
def test_read_map_never_raises(doc):
    m = read_map(doc)
    if m is None:
        return
    assert m.source in SOURCES
    nodes = doc.get("nodes")
    count = len(nodes) if isinstance(nodes, list) else 0
    assert set(m.bones) <= set(BONE_NAMES) and set(m.pointers) == set(m.bones)
    for node in m.bones.values():
        assert type(node) is int and 0 <= node < count
    for p in m.problems:
        assert isinstance(p.kind, str) and p.pointer.startswith("/") and isinstance(p.params, dict)
