"""One test per hostile case of the robustness issue: the exact clean error line
(``skelcli: error: FILE: /pointer: message``, exit 2) through the CLI, the same
AssetError through ``skelcli.load``, bounded memory (by traced sizes; times are
benchmarks/run.py's), no crash sign (tests/crash.py), nothing read outside
the asset's folder, nothing fetched, and atomic ``-o`` outputs.

Every hostile file is built here, in a temporary folder, from ``gltfgen.rig()``.
"""

from __future__ import annotations

import copy
import json
import os
import resource
import socket
import struct
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from crash import assert_no_crash
from gltfgen import chain, flat, glb, rig

import skelcli
from skelcli.cli import cli
from skelcli.errors import AssetError

OUTSIDE = "points outside the asset's folder (refused; --allow-outside lifts this)"


# ------------------------------------------------------------------ helpers
def invoke(*args: str, env: dict | None = None):
    """Run the CLI in-process; any crash sign (traceback, internal error, SK001...) fails."""
    r = CliRunner().invoke(cli, [str(a) for a in args], env=env)
    assert_no_crash(r)
    return r


def fails(args, file, pointer: str, message: str) -> None:
    """The command exits 2 with exactly one clean line on stderr and nothing on stdout."""
    r = invoke(*args)
    want = (
        f"skelcli: error: {file}: {pointer}: {message}\n"
        if pointer
        else f"skelcli: error: {file}: {message}\n"
    )
    assert (r.exit_code, r.stderr) == (2, want), r.output
    assert r.stdout == ""


def load_fails(path, pointer: str, message: str, then=None) -> AssetError:
    with pytest.raises(AssetError) as e:
        asset = skelcli.load(path)
        if then is not None:
            then(asset)
    assert (e.value.file, e.value.pointer, e.value.message) == (str(path), pointer, message)
    return e.value


def check_reports(path) -> None:
    """`skelcli check` turns any unreadable file into a finding (exit 1), never a traceback."""
    for fmt in ("text", "json"):
        r = invoke("check", path, "-f", fmt)  # invoke() fails on any crash sign
        assert r.exit_code in (0, 1), r.output


def ibm(asset):
    return asset.skeleton(0).inverse_bind_matrices()


def sample(asset):
    clip = asset.animation(0)
    return clip.sample(np.array([0.0, 0.5]))


@pytest.fixture
def model(tmp_path):
    """write(doc_or_mutator, name) -> path of a .gltf in tmp_path/asset/ (data: URI buffer)."""
    folder = tmp_path / "asset"
    folder.mkdir()
    base, _ = rig()

    def write(mutate=None, name="m.gltf", raw: bytes | None = None, doc=None) -> Path:
        p = folder / name
        if raw is not None:
            p.write_bytes(raw)
            return p
        d = copy.deepcopy(doc if doc is not None else base)
        if mutate is not None:
            mutate(d)
        p.write_text(json.dumps(d), encoding="utf-8")
        return p

    write.folder = folder
    return write


@pytest.fixture
def external(tmp_path):
    """A rig whose buffer is an external file; returns (folder, doc, bin bytes)."""
    folder = tmp_path / "asset"
    folder.mkdir(exist_ok=True)
    doc, binary = rig(uri="rig.bin")
    return folder, doc, binary


@pytest.fixture
def no_network(monkeypatch):
    """Any attempt to open a network connection fails the test."""
    calls = []

    def refuse(*a, **k):
        calls.append(a)
        raise AssertionError(f"network access attempted: {a}")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    monkeypatch.setattr(socket, "getaddrinfo", refuse)
    return calls


OPENED: list[str] | None = None


def _audit(event, args):
    if OPENED is not None and event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
        OPENED.append(os.fsdecode(args[0]))


sys.addaudithook(_audit)


@pytest.fixture
def opened():
    """Paths opened while the test runs (via the audit hook)."""
    global OPENED
    OPENED = []
    yield OPENED
    OPENED = None


# ------------------------------------------------------------------ path escapes
def _escape_case(tmp_path, external, uri: str):
    folder, doc, binary = external
    secret = tmp_path / "secret.bin"
    secret.write_bytes(binary)  # a valid buffer, so only the folder rule stops it
    d = copy.deepcopy(doc)
    d["buffers"][0]["uri"] = uri
    p = folder / "m.gltf"
    p.write_text(json.dumps(d))
    return p, secret


@pytest.mark.parametrize(
    "uri",
    [
        "../secret.bin",
        "%2e%2e/secret.bin",
        "%2E%2E%2Fsecret.bin",
        "sub/../../secret.bin",
        "./../secret.bin",
    ],
)
def test_relative_escape_refused(tmp_path, external, opened, uri):
    p, secret = _escape_case(tmp_path, external, uri)
    (p.parent / "sub").mkdir()
    opened.clear()
    msg = f"'{uri}' {OUTSIDE}"
    fails(["tree", p], p, "/buffers/0/uri", msg)
    fails(["fk", p, "--skinning"], p, "/buffers/0/uri", msg)
    load_fails(p, "/buffers/0/uri", msg)
    check_reports(p)
    assert str(secret) not in opened


@pytest.mark.parametrize(
    "uri,msg",
    [
        ("ABS", "absolute path 'ABS' refused (outside the asset's folder)"),
        ("/etc/passwd", "absolute path '/etc/passwd' refused (outside the asset's folder)"),
        ("%2Fetc%2Fpasswd", "absolute path '%2Fetc%2Fpasswd' refused (outside the asset's folder)"),
        (
            "C:\\Windows\\win.ini",
            "absolute path 'C:\\Windows\\win.ini' refused (outside the asset's folder)",
        ),
        (
            "\\\\server\\share\\a.bin",
            "absolute path '\\\\server\\share\\a.bin' refused (outside the asset's folder)",
        ),
    ],
)
def test_absolute_path_refused(tmp_path, external, opened, uri, msg):
    if uri == "ABS":
        from skelcli.file.document import _cut

        uri = str(tmp_path / "secret.bin")
        msg = msg.replace("ABS", _cut(uri))  # long URIs are cut to 60 characters in messages
    p, secret = _escape_case(tmp_path, external, uri)
    opened.clear()
    fails(["fk", p, "--skinning"], p, "/buffers/0/uri", msg)
    load_fails(p, "/buffers/0/uri", msg)
    check_reports(p)
    assert str(secret) not in opened


def test_symlink_pointing_out_refused(tmp_path, external, opened):
    p, secret = _escape_case(tmp_path, external, "link.bin")
    (p.parent / "link.bin").symlink_to(secret)
    opened.clear()
    fails(["fk", p, "--skinning"], p, "/buffers/0/uri", f"'link.bin' {OUTSIDE}")
    load_fails(p, "/buffers/0/uri", f"'link.bin' {OUTSIDE}")
    check_reports(p)
    assert str(secret) not in opened and str(p.parent / "link.bin") not in opened


def test_symlinked_folder_pointing_out_refused(tmp_path, external):
    p, _secret = _escape_case(tmp_path, external, "up/secret.bin")
    (p.parent / "up").symlink_to(tmp_path)
    fails(["fk", p, "--skinning"], p, "/buffers/0/uri", f"'up/secret.bin' {OUTSIDE}")


def test_symlink_inside_the_folder_is_fine(tmp_path, external):
    folder, doc, binary = external
    (folder / "data").mkdir()
    (folder / "data" / "real.bin").write_bytes(binary)
    (folder / "rig.bin").symlink_to(folder / "data" / "real.bin")
    p = folder / "m.gltf"
    p.write_text(json.dumps(doc))
    assert invoke("fk", p, "--skinning").exit_code == 0


@pytest.mark.parametrize(
    "uri,scheme",
    [
        ("file:///etc/passwd", "file"),
        ("FILE:../secret.bin", "FILE"),
        ("ftp://example.com/a.bin", None),
        ("smb://host/share", "smb"),
        ("javascript:alert(1)", "javascript"),
    ],
)
def test_other_schemes_refused(tmp_path, external, no_network, uri, scheme):
    p, _ = _escape_case(tmp_path, external, uri)
    msg = (
        f"URI scheme '{scheme}:' is not supported (only relative paths and data:)"
        if scheme
        else f"remote URI '{uri}' is never fetched"
    )
    fails(["fk", p, "--skinning"], p, "/buffers/0/uri", msg)
    fails(["fk", p, "--skinning", "--allow-outside"], p, "/buffers/0/uri", msg)
    load_fails(p, "/buffers/0/uri", msg)
    assert not no_network


@pytest.mark.parametrize(
    "uri",
    [
        "http://example.com/rig.bin",
        "https://example.com/rig.bin",
        "HTTPS://EXAMPLE.COM/rig.bin",
        "http://127.0.0.1:9/rig.bin",
        "https://[::1]/rig.bin",
    ],
)
def test_remote_uri_never_fetched(tmp_path, external, no_network, uri):
    p, _ = _escape_case(tmp_path, external, uri)
    msg = f"remote URI '{uri}' is never fetched"
    for extra in ([], ["--allow-outside"]):
        fails(["tree", p, *extra], p, "/buffers/0/uri", msg)
        fails(["fk", p, "--skinning", *extra], p, "/buffers/0/uri", msg)
    load_fails(p, "/buffers/0/uri", msg)
    check_reports(p)
    assert not no_network


def test_allow_outside_lifts_the_folder_rule_only(tmp_path, external, no_network):
    p, secret = _escape_case(tmp_path, external, "../secret.bin")
    r = invoke("fk", p, "--skinning", "--allow-outside", "-f", "json")
    assert r.exit_code == 0, r.output
    assert skelcli.load(p, allow_outside=True).skeleton(0).inverse_bind_matrices().shape == (
        4,
        4,
        4,
    )
    p2, _ = _escape_case(tmp_path, external, str(secret))  # absolute: allowed too
    assert invoke("fk", p2, "--skinning", "--allow-outside").exit_code == 0
    assert not no_network


def test_uri_to_a_device_or_directory_refused(tmp_path, external):
    folder, doc, _binary = external
    os.mkfifo(folder / "fifo.bin")  # would block forever if opened
    for uri, msg in (
        ("fifo.bin", "'fifo.bin' is not a regular file"),
        (".", "cannot read '.': Is a directory"),
        ("", "empty URI"),
        ("a%00b", "URI contains a NUL byte"),
    ):
        d = copy.deepcopy(doc)
        d["buffers"][0]["uri"] = uri
        p = folder / "m.gltf"
        p.write_text(json.dumps(d))
        fails(["fk", p, "--skinning"], p, "/buffers/0/uri", msg)
    d = copy.deepcopy(doc)
    d["buffers"][0]["uri"] = "/dev/zero"
    p.write_text(json.dumps(d))
    fails(
        ["fk", p, "--skinning", "--allow-outside"],
        p,
        "/buffers/0/uri",
        "'/dev/zero' is not a regular file",
    )


def test_missing_and_short_external_buffer(external):
    folder, doc, binary = external
    p = folder / "m.gltf"
    p.write_text(json.dumps(doc))
    fails(["fk", p, "--skinning"], p, "/buffers/0/uri", "referenced file 'rig.bin' not found")
    (folder / "rig.bin").write_bytes(binary[:100])
    fails(
        ["fk", p, "--skinning"],
        p,
        "/buffers/0/uri",
        f"file 'rig.bin' holds 100 bytes, byteLength says {len(binary)}",
    )
    assert invoke("tree", p).exit_code == 0  # tree reads no buffer at all


# ------------------------------------------------------------------ lying GLB
@pytest.fixture
def good_glb():
    doc, binary = rig(uri=None)
    return doc, binary, glb(doc, binary)


def _glb_case(model, name, raw, args=("tree",)):
    p = model(raw=raw, name=name)
    return p, [args[0], p, *args[1:]]


def test_glb_chunk_longer_than_file(model, good_glb):
    _, _, g = good_glb
    p, args = _glb_case(model, "m.glb", g[:12] + struct.pack("<I", 1 << 31) + g[16:])
    fails(args, p, "", f"GLB chunk at byte 12 claims {1 << 31} bytes, only {len(g) - 20} left")
    load_fails(p, "", f"GLB chunk at byte 12 claims {1 << 31} bytes, only {len(g) - 20} left")
    check_reports(p)


def test_glb_chunk_not_aligned(model, good_glb):
    _, _, g = good_glb
    jlen = struct.unpack_from("<I", g, 12)[0]
    p, args = _glb_case(model, "m.glb", g[:12] + struct.pack("<I", jlen - 1) + g[16:])
    fails(args, p, "", f"GLB chunk at byte 12 length {jlen - 1} is not a multiple of 4")
    check_reports(p)


def test_glb_header_length_lies(model, good_glb):
    _, _, g = good_glb
    p, args = _glb_case(model, "m.glb", g[:8] + struct.pack("<I", len(g) + 400) + g[12:])
    fails(args, p, "", f"GLB header length {len(g) + 400} exceeds the file size {len(g)}")
    p, args = _glb_case(model, "n.glb", g[:8] + struct.pack("<I", len(g) - 2) + g[12:])
    fails(args, p, "", f"GLB length {len(g) - 2} is not a multiple of 4")
    p, args = _glb_case(model, "o.glb", g[:8] + struct.pack("<I", 8) + g[12:])
    fails(args, p, "", "GLB header length 8 leaves no room for a JSON chunk")


def test_glb_missing_bin_chunk(model, good_glb):
    doc, _, _ = good_glb
    p, args = _glb_case(model, "m.glb", glb(doc, None), ("fk", "--skinning"))
    fails(args, p, "/buffers/0", "buffer has no uri and there is no GLB BIN chunk")
    load_fails(p, "/buffers/0", "buffer has no uri and there is no GLB BIN chunk", ibm)
    assert invoke("tree", p).exit_code == 0  # tree needs no buffer
    check_reports(p)


def test_glb_bin_chunk_shorter_than_buffer(model, good_glb):
    doc, binary, _ = good_glb
    d = copy.deepcopy(doc)
    d["buffers"][0]["byteLength"] = len(binary) + 4096
    p, args = _glb_case(model, "m.glb", glb(d, binary), ("fk", "--skinning"))
    fails(
        args,
        p,
        "/buffers/0",
        f"buffer holds {len(binary)} bytes, byteLength says {len(binary) + 4096}",
    )


def test_glb_wrong_magic(model, good_glb):
    _, _, g = good_glb
    p, args = _glb_case(model, "m.glb", b"gltF" + g[4:])
    fails(args, p, "", "not a GLB file: magic b'gltF', expected b'glTF'")
    load_fails(p, "", "not a GLB file: magic b'gltF', expected b'glTF'")
    check_reports(p)


def test_glb_wrong_version(model, good_glb):
    _, _, g = good_glb
    p, args = _glb_case(model, "m.glb", g[:4] + struct.pack("<I", 1) + g[8:])
    fails(args, p, "", "unsupported GLB version 1 (expected 2)")
    check_reports(p)


@pytest.mark.parametrize("keep", [0, 3, 11])
def test_glb_truncated_header(model, good_glb, keep):
    _, _, g = good_glb
    p, args = _glb_case(model, "m.glb", g[:keep])
    msg = (
        f"not a GLB file: only {keep} bytes, shorter than the 12-byte header"
        if keep < 4
        else "GLB header truncated (file shorter than 12 bytes)"
    )
    fails(args, p, "", msg)
    check_reports(p)


@pytest.mark.parametrize("frac", [0.25, 0.5, 0.99])
def test_glb_truncated_body(model, good_glb, frac):
    _, _, g = good_glb
    n = int(len(g) * frac)
    p, args = _glb_case(model, "m.glb", g[:n])
    fails(args, p, "", f"GLB header length {len(g)} exceeds the file size {n}")
    check_reports(p)


def test_glb_chunk_header_truncated_and_json_chunk_order(model, good_glb):
    _doc, _binary, g = good_glb
    body = g[12:] + b"\0\0\0\0"  # 4 stray bytes: half a chunk header
    p, args = _glb_case(model, "m.glb", g[:8] + struct.pack("<I", len(g) + 4) + body)
    fails(args, p, "", f"GLB chunk header at byte {len(g)} truncated")
    only_bin = struct.pack("<II", 4, 0x004E4942) + b"\0" * 4
    p, args = _glb_case(
        model, "n.glb", struct.pack("<III", 0x46546C67, 2, 12 + len(only_bin)) + only_bin
    )
    fails(args, p, "", "GLB first chunk is not a JSON chunk")


# ------------------------------------------------------------------ allocation bombs
def _peak(fn) -> int:
    """Peak traced Python/numpy allocation (bytes) while ``fn`` runs: the refusal happens
    before allocating when this stays far below what the claimed sizes would need."""
    tracemalloc.start()
    try:
        fn()
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak


@pytest.mark.parametrize("count", [1 << 31, (1 << 53) + 1, 10**30])
def test_accessor_count_bomb_refused_before_allocating(model, count):
    """An accessor claiming 2^31 (and more) elements over a 256-byte bufferView of a 1 KB buffer."""
    p = model(lambda d: d["accessors"][0].update(count=count))
    need = 64 * (count - 1) + 64
    msg = f"{count} elements need {need} bytes, bufferView has 256"
    peak = _peak(lambda: load_fails(p, "/accessors/0", msg, ibm))
    assert peak < 8 << 20, peak  # 2^31 matrices would be 128 GiB
    peak = _peak(lambda: fails(["fk", p, "--skinning"], p, "/accessors/0", msg))
    assert peak < 8 << 20, peak
    check_reports(p)


def test_accessor_without_buffer_view_bomb(model):
    def mutate(d):
        d["accessors"][0].pop("bufferView")
        d["accessors"][0]["count"] = 1 << 31

    p = model(mutate)
    msg = "accessor without a bufferView claims 2147483648 elements, more than 256 MiB of zeros (refused)"
    peak = _peak(lambda: load_fails(p, "/accessors/0/count", msg, ibm))
    assert peak < 8 << 20, peak
    fails(["fk", p, "--skinning"], p, "/accessors/0/count", msg)
    check_reports(p)


def test_sparse_count_bomb(model):
    p = model(
        lambda d: d["accessors"][0].update(
            sparse={
                "count": 1 << 31,
                "indices": {"bufferView": 0, "componentType": 5125},
                "values": {"bufferView": 0},
            }
        )
    )
    fails(
        ["fk", p, "--skinning"],
        p,
        "/accessors/0/sparse/count",
        "sparse count 2147483648 exceeds accessor count 4",
    )


def test_offsets_and_strides_outside_the_buffer(model):
    cases = [
        (
            lambda d: d["accessors"][0].update(byteOffset=1 << 62),
            "/accessors/0",
            f"4 elements need {(1 << 62) + 256} bytes, bufferView has 256",
        ),
        (
            lambda d: d["bufferViews"][0].update(byteOffset=1 << 62),
            "/bufferViews/0",
            f"bufferView [{1 << 62}, {(1 << 62) + 256}) exceeds buffer 0 (352 bytes)",
        ),
        (
            lambda d: d["bufferViews"][0].update(byteLength=1 << 40),
            "/bufferViews/0",
            f"bufferView [0, {1 << 40}) exceeds buffer 0 (352 bytes)",
        ),
        (
            lambda d: d["bufferViews"][0].update(byteStride=1 << 40),
            "/bufferViews/0/byteStride",
            f"byteStride {1 << 40} must be a multiple of 4 in 4..252",
        ),
        (
            lambda d: d["bufferViews"][0].update(byteStride=32),
            "/accessors/0",
            "byteStride 32 is smaller than the element size 64",
        ),
        (
            lambda d: d["accessors"][0].update(byteOffset=2),
            "/accessors/0",
            "byteOffset 2 is not a multiple of the component size 4",
        ),
        (
            lambda d: d["buffers"][0].update(byteLength=1 << 62),
            "/buffers/0",
            f"buffer holds 352 bytes, byteLength says {1 << 62}",
        ),
        (
            lambda d: d["accessors"][0].update(componentType=5124),
            "/accessors/0/componentType",
            "unknown componentType 5124",
        ),
        (
            lambda d: d["accessors"][0].update(type="MAT5"),
            "/accessors/0/type",
            "unknown accessor type 'MAT5'",
        ),
        (
            lambda d: d["accessors"][0].update(type="VEC3"),
            "/skins/0/inverseBindMatrices",
            "inverseBindMatrices must be a MAT4 accessor",
        ),
        (
            lambda d: d["accessors"][0].update(count=2),
            "/skins/0/inverseBindMatrices",
            "2 inverse bind matrices for 4 joints",
        ),
    ]
    for k, (mutate, ptr, msg) in enumerate(cases):
        p = model(mutate, name=f"m{k}.gltf")
        fails(["fk", p, "--skinning"], p, ptr, msg)
        load_fails(p, ptr, msg, ibm)
        check_reports(p)


def test_fps_with_huge_clip_or_huge_fps_is_refused_before_allocating(model):
    def long_clip(d):  # last key at 1e9 s
        t = d["animations"][0]["samplers"][0]["input"]
        d["accessors"][t]["max"] = [1e9]
        d["buffers"][0]["uri"] = _patch_floats(d, t, [0.0, 0.5, 1e9])

    p = model(long_clip)
    got = []
    peak = _peak(
        lambda: got.append(
            invoke("fk", p, "-a", "0", "--fps", "30", "-f", "npy", "-o", p.parent / "o.npy")
        )
    )
    assert peak < 8 << 20, peak  # 3e10 frames x 4 matrices were never allocated
    r = got[0]
    from skelcli.limits import MAX_MATRICES, MAX_TEXT_MATRICES

    assert r.exit_code == 2 and r.stderr == (
        "skelcli: error: --fps 30 over the clip's 1e+09 s is 3e+10 frames, more than the limit of "
        f"{MAX_MATRICES // 4:,} frames for this request\n"
    ), r.output  # 4 nodes in the skin
    r = invoke("fk", p, "-a", "0", "--fps", "1000000")  # 1e15 frames as text
    assert (
        r.exit_code == 2
        and f"frames, more than the limit of {MAX_TEXT_MATRICES // 4:,}" in r.stderr
    )
    q = model(name="short.gltf")
    peak = _peak(
        lambda: got.append(invoke("fk", q, "-a", "0", "--fps", "1000000"))
    )  # 1e6 frames × 4 as text
    r = got[-1]
    assert r.exit_code == 2 and r.stderr.startswith(
        "skelcli: error: --fps 1e+06 over the clip's 1 s"
    )
    assert peak < 8 << 20, peak
    assert not (p.parent / "o.npy").exists()


def _patch_floats(d: dict, acc: int, values: list[float]) -> str:
    """Rewrite accessor ``acc`` (float32) in buffer 0's data: URI; returns the new URI."""
    import base64

    uri = d["buffers"][0]["uri"]
    head, _, payload = uri.partition(",")
    buf = bytearray(base64.b64decode(payload))
    view = d["bufferViews"][d["accessors"][acc]["bufferView"]]
    off = view.get("byteOffset", 0) + d["accessors"][acc].get("byteOffset", 0)
    buf[off : off + 4 * len(values)] = np.array(values, dtype="<f4").tobytes()
    return head + "," + base64.b64encode(bytes(buf)).decode()


# ------------------------------------------------------------------ deep and wide
# 100,000 nodes with SKELCLI_LONG (.ci/run), a scaling run of 12 s; 10,000 otherwise: as deep
# past Python's recursion limit, a tenth of the time
BIG = 100_000 if os.environ.get("SKELCLI_LONG") == "1" else 10_000


@pytest.fixture(scope="module")
def big(tmp_path_factory):
    folder = tmp_path_factory.mktemp("big")
    (folder / "chain.gltf").write_text(json.dumps(chain(BIG)))
    (folder / "flat.gltf").write_text(json.dumps(flat(BIG)))
    return folder


@pytest.mark.parametrize("kind", ["chain", "flat"])
def test_big_trees_through_tree_and_fk(big, kind):
    """Depth and width BIG - 1 (99,999 in the long run): every command completes with output
    linear in the node count (bounded line width). Their times are benchmarks/run.py's target
    8."""
    p = big / f"{kind}.gltf"
    for args in (
        ["tree", p],
        ["tree", p, "--json"],
        ["fk", p, "-f", "npy", "-o", big / "w.npy"],
        ["fk", p, "-f", "csv", "-o", big / "w.csv"],
        ["fk", p, "--scene", "--relative-to", "n5", "-f", "npy", "-o", big / "r.npy"],
        ["check", p, "-f", "json"],
    ):
        r = invoke(*args)
        assert r.exit_code in ((0, 1) if args[0] == "check" else (0,)), r.output[-500:]
        if args[0] == "tree" and "--json" not in args:
            lines = r.stdout.splitlines()
            assert len(lines) == BIG + 1  # title + one line per node
            assert max(map(len, lines)) < 220  # bounded width: output linear in the node count
            assert len(r.stdout) < 250 * (BIG + 1)
    w = np.load(big / "w.npy")
    assert w.shape == (1, BIG, 4, 4)
    if kind == "chain":
        doc = json.loads(invoke("tree", p, "--json").stdout)
        assert doc["hierarchies"][0]["nodes"][-1]["depth"] == BIG - 1


def test_deep_chain_in_a_real_process(big):
    """No recursion limit in a real interpreter (the timeout only catches a hang)."""
    r = subprocess.run(
        [sys.executable, "-m", "skelcli", "tree", str(big / "chain.gltf"), "--scene"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0 and r.stderr == "", r.stderr
    lines = r.stdout.splitlines()
    last = BIG - 1
    assert lines[-1].startswith("┆+") and lines[-1].endswith(f"n{last}  #{last} node {last}")


def test_deep_tree_text_keeps_its_shape():
    """Below the guide limit lines keep the last MAX_GUIDES guide columns."""
    import tempfile

    from skelcli.commands.tree.render import MAX_GUIDES

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "c.gltf"
        p.write_text(json.dumps(chain(MAX_GUIDES + 5)))
        out = invoke("tree", p).stdout.splitlines()
    assert out[1] == "n0  #0 node 0"
    assert out[MAX_GUIDES + 1].startswith(" " * 4 * (MAX_GUIDES - 1) + "└── n")
    assert out[-1].startswith("┆+") and len(out[-1]) == len(out[-2]) + len("┆+5 ") - len("┆+4 ")


# ------------------------------------------------------------------ data: URIs
def test_data_uri_decoded_once(model, monkeypatch):
    import skelcli.file.document as document

    calls = []
    real = document.decode_data_uri

    def counting(uri, *a, **k):
        calls.append(len(uri))
        return real(uri, *a, **k)

    monkeypatch.setattr(document, "decode_data_uri", counting)
    p = model()
    r = invoke("fk", p, "-a", "0", "--fps", "10", "--skinning", "-f", "json")
    assert r.exit_code == 0, r.output
    assert len(calls) == 1  # IBMs and two samplers read from one buffer, decoded once
    asset = skelcli.load(p)
    ibm(asset), sample(asset), ibm(asset)
    assert len(calls) == 2


@pytest.mark.parametrize(
    "uri,msg",
    [
        (
            "data:text/plain;base64,AAAA",
            "data: URI has MIME type 'text/plain', expected one of "
            "application/octet-stream, application/gltf-buffer",
        ),
        ("data:application/octet-stream,AAAA", "data: URI is not base64-encoded"),
        ("data:application/octet-stream;base64,!!!!", "data: URI holds invalid base64"),
    ],
)
def test_bad_data_uris(model, uri, msg):
    p = model(lambda d: d["buffers"][0].update(uri=uri))
    fails(["fk", p, "--skinning"], p, "/buffers/0/uri", msg)
    load_fails(p, "/buffers/0/uri", msg, ibm)
    check_reports(p)


def test_data_uri_mime_gltf_buffer_accepted(model):
    p = model(
        lambda d: d["buffers"][0].update(
            uri=d["buffers"][0]["uri"].replace(
                "application/octet-stream", "application/gltf-buffer"
            )
        )
    )
    assert invoke("fk", p, "--skinning").exit_code == 0


# ------------------------------------------------------------------ wrong JSON types
WRONG = [  # (where, value, pointer, message)
    ("joint", "1", "/skins/0/joints/0", 'expected an index into nodes, got "1"'),
    ("joint", 1.5, "/skins/0/joints/0", "expected an index into nodes, got 1.5"),
    ("joint", -1, "/skins/0/joints/0", "nodes index -1 out of range (6 nodes)"),
    ("joint", 6, "/skins/0/joints/0", "nodes index 6 out of range (6 nodes)"),
    ("joint", 2**64, "/skins/0/joints/0", f"nodes index {2**64} out of range (6 nodes)"),
    (
        "joint",
        10**40,
        "/skins/0/joints/0",
        "nodes index an integer of 41 digits out of range (6 nodes)",
    ),
    ("joint", None, "/skins/0/joints/0", "expected an index into nodes, got null"),
    ("joint", True, "/skins/0/joints/0", "expected an index into nodes, got true"),
    ("joint", [1], "/skins/0/joints/0", "expected an index into nodes, got an array of 1"),
    ("joint", {}, "/skins/0/joints/0", "expected an index into nodes, got an object"),
    ("child", "2", "/nodes/1/children/0", 'expected an index into nodes, got "2"'),
    ("child", -3, "/nodes/1/children/0", "nodes index -3 out of range (6 nodes)"),
    ("child", 2.5, "/nodes/1/children/0", "expected an index into nodes, got 2.5"),
    ("child", 1e300, "/nodes/1/children/0", "expected an index into nodes, got 1e+300"),
    ("child", False, "/nodes/1/children/0", "expected an index into nodes, got false"),
    ("children", 2, "/nodes/1/children", "expected an array, got 2"),
    ("children", None, "/nodes/1/children", "expected an array, got null"),
    ("nodes", {}, "/nodes", "expected an array, got an object"),
    ("nodes", "x", "/nodes", 'expected an array, got "x"'),
    ("node", None, "/nodes/2", "expected an object, got null"),
    ("node", [], "/nodes/2", "expected an object, got an array of 0"),
    ("skins", None, "/skins", "expected an array, got null"),
    ("skin", 7, "/skins/0", "expected an object, got 7"),
    ("skinjoints", "all", "/skins/0/joints", 'expected an array, got "all"'),
    ("skinjoints", [], "/skins/0/joints", "expected at least one joint, got an empty array"),
    ("translation", "abc", "/nodes/1/translation", 'expected an array of 3 numbers, got "abc"'),
    (
        "translation",
        [1, 2],
        "/nodes/1/translation",
        "expected an array of 3 numbers, got an array of 2",
    ),
    (
        "translation",
        [1, "2", 3],
        "/nodes/1/translation",
        "expected an array of 3 numbers, got an array of 3",
    ),
    (
        "translation",
        [1, None, 3],
        "/nodes/1/translation",
        "expected an array of 3 numbers, got an array of 3",
    ),
    (
        "translation",
        [1, True, 3],
        "/nodes/1/translation",
        "expected an array of 3 numbers, got an array of 3",
    ),
    (
        "translation",
        [10**400, 0, 0],
        "/nodes/1/translation",
        "expected finite numbers, element 0 is an integer of 401 digits",
    ),
    ("rotation", None, "/nodes/1/rotation", "expected an array of 4 numbers, got null"),
    ("scale", {}, "/nodes/1/scale", "expected an array of 3 numbers, got an object"),
    ("matrix", [1] * 15, "/nodes/1/matrix", "expected an array of 16 numbers, got an array of 15"),
    ("skinname", 5, "/skins/0/name", "expected a string, got 5"),
    ("scene", -1, "/scene", "scenes index -1 out of range (1 scene)"),
    ("scene", "0", "/scene", 'expected an index into scenes, got "0"'),
    ("scene", 0.5, "/scene", "expected an index into scenes, got 0.5"),
    ("scene", 1.0, "/scene", "scenes index 1 out of range (1 scene)"),
    ("scenenodes", [99], "/scenes/0/nodes/0", "nodes index 99 out of range (6 nodes)"),
    ("scenenodes", None, "/scenes/0/nodes", "expected an array, got null"),
]


def _apply(d: dict, where: str, v) -> None:
    target = {
        "joint": lambda: d["skins"][0]["joints"].__setitem__(0, v),
        "child": lambda: d["nodes"][1]["children"].__setitem__(0, v),
        "children": lambda: d["nodes"][1].__setitem__("children", v),
        "nodes": lambda: d.__setitem__("nodes", v),
        "node": lambda: d["nodes"].__setitem__(2, v),
        "skins": lambda: d.__setitem__("skins", v),
        "skin": lambda: d["skins"].__setitem__(0, v),
        "skinjoints": lambda: d["skins"][0].__setitem__("joints", v),
        "skinname": lambda: d["skins"][0].__setitem__("name", v),
        "scene": lambda: d.__setitem__("scene", v),
        "scenenodes": lambda: d["scenes"][0].__setitem__("nodes", v),
    }
    if where in target:
        target[where]()
    else:
        d["nodes"][1][where] = v


@pytest.mark.parametrize("where,value,ptr,msg", WRONG, ids=[f"{w[0]}={w[1]!r}"[:40] for w in WRONG])
def test_wrong_json_types(model, where, value, ptr, msg):
    p = model(lambda d: _apply(d, where, value))
    args = ["tree", p, "--scene"] if where.startswith("scene") else ["tree", p]
    fails(args, p, ptr, msg)
    fails(["fk", p, *args[2:]], p, ptr, msg)
    if not where.startswith("scene"):
        load_fails(p, ptr, msg, lambda a: a.skeleton(0) if a.nskins else None)
    check_reports(p)


ANIM_WRONG = [
    (
        lambda d: d["animations"][0]["channels"][0].update(target=None),
        "/animations/0/channels/0/target",
        "expected an object, got null",
    ),
    (
        lambda d: d["animations"][0]["channels"][0]["target"].update(node="x"),
        "/animations/0/channels/0/target/node",
        'expected an index into nodes, got "x"',
    ),
    (
        lambda d: d["animations"][0]["channels"][0]["target"].update(path=5),
        "/animations/0/channels/0/target/path",
        "expected a string, got 5",
    ),
    (
        lambda d: d["animations"][0]["channels"][0].update(sampler=-1),
        "/animations/0/channels/0/sampler",
        "samplers index -1 out of range (2 samplers)",
    ),
    (
        lambda d: d["animations"][0]["samplers"][0].update(input=99),
        "/animations/0/samplers/0/input",
        "accessors index 99 out of range (4 accessors)",
    ),
    (
        lambda d: d["animations"][0]["samplers"][0].update(interpolation="SMOOTH"),
        "/animations/0/samplers/0/interpolation",
        'expected LINEAR, STEP or CUBICSPLINE, got "SMOOTH"',
    ),
    (
        lambda d: d["animations"][0]["samplers"][0].update(interpolation="CUBICSPLINE"),
        "/animations/0/channels/0/sampler",
        "channel 0 (rotation of node 2 'joint1'): CUBICSPLINE sampler with 3 keys needs 9 output values, has 3",
    ),
    (
        lambda d: d["animations"][0]["samplers"][0].update(input=2),
        "/animations/0/samplers/0/input",
        "sampler input must be a SCALAR accessor",
    ),
    (
        lambda d: d["animations"][0]["samplers"][0].update(output=3),
        "/animations/0/channels/0",
        "a rotation channel needs 4 components per output value, sampler 0 has 3",
    ),
    (lambda d: d["animations"][0].update(name=7), "/animations/0/name", "expected a string, got 7"),
    (lambda d: d.update(animations={}), "/animations", "expected an array, got an object"),
]


@pytest.mark.parametrize("k", range(len(ANIM_WRONG)))
def test_wrong_animation_json(model, k):
    mutate, ptr, msg = ANIM_WRONG[k]
    p = model(mutate)
    fails(["fk", p, "-a", "0", "-t", "0.25"], p, ptr, msg)
    fails(["fk", p, "-a", "0", "--fps", "10"], p, ptr, msg)
    load_fails(p, ptr, msg, sample)
    check_reports(p)


# ------------------------------------------------------------------ JSON syntax
@pytest.mark.parametrize(
    "raw,msg",
    [
        (b'{"asset":' + b"[" * 10_000 + b"]" * 10_000 + b"}", "invalid JSON: nested too deeply"),
        (
            b'{"asset":{"version":"2.0","extras":'
            + b'{"a":' * 10_000
            + b"1"
            + b"}" * 10_000
            + b"}}",
            "invalid JSON: nested too deeply",
        ),
        (b"[" * 200_000, "invalid JSON: nested too deeply"),
        (b'{"asset":{"version":"2.0\xff"}}', "invalid UTF-8 at byte 24"),
        (b'{"asset":{"version":"\xed\xa0\x80"}}', "invalid UTF-8 at byte 21"),  # a UTF-16 surrogate
        (b"\xef\xbb\xbf{}", "JSON must not start with a byte order mark"),
        (b"", "invalid JSON: Expecting value (line 1, column 1)"),
        (b'{"asset": }', "invalid JSON: Expecting value (line 1, column 11)"),
        (b'{"nodes": [], "nodes": {}}', "/nodes: expected an array, got an object"),
        (b"[]", "the glTF JSON must be an object"),
        (b'"glTF"', "the glTF JSON must be an object"),
        (b"\x00" * 64, "invalid JSON: Expecting value (line 1, column 1)"),
        (
            b'{"scene": 1' + b"0" * 5000 + b"}",
            "invalid JSON: Exceeds the limit (4300 digits) for integer string conversion: value has 5001 digits",
        ),
    ],
)
def test_bad_json_text(model, raw, msg):
    p = model(raw=raw)
    ptr, _, m = msg.partition(": ") if msg.startswith("/") else ("", "", msg)
    for cmd in (["tree", p], ["fk", p], ["tree", p, "--scene"]):
        fails(cmd, p, ptr, m)
    load_fails(p, ptr, m)
    check_reports(p)


def test_missing_file_and_directory(tmp_path):
    fails(["tree", tmp_path / "nope.gltf"], tmp_path / "nope.gltf", "", "no such file")
    d = tmp_path / "dir.gltf"
    d.mkdir()
    r = invoke("tree", d)  # a folder holding no model (whatever its name): a usage error, exit 2
    assert r.exit_code == 2 and "the folder holds no model" in r.stderr
    load_fails(d, "", "is a directory, not a glTF file")


# ------------------------------------------------------------------ NaN / Inf
@pytest.mark.parametrize(
    "text,key,msg",
    [
        (
            "[NaN,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]",
            "matrix",
            "expected finite numbers, element 0 is NaN",
        ),
        (
            "[1,0,0,0, 0,1,0,0, 0,0,1,0, Infinity,0,0,1]",
            "matrix",
            "expected finite numbers, element 12 is Infinity",
        ),
        (
            "[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,-1e999,0,1]",
            "matrix",
            "expected finite numbers, element 13 is -Infinity",
        ),
        ("[0, 1e400, 0]", "translation", "expected finite numbers, element 1 is Infinity"),
        ("[0, 0, 0, NaN]", "rotation", "expected finite numbers, element 3 is NaN"),
        ("[1, 1, -Infinity]", "scale", "expected finite numbers, element 2 is -Infinity"),
    ],
)
def test_nan_inf_in_node_transforms(model, text, key, msg):
    base, _ = rig()
    base["nodes"][1].pop(key, None)
    raw = json.dumps(base).replace('"name": "joint0"', f'"name": "joint0", "{key}": {text}', 1)
    p = model(raw=raw.encode())
    fails(["fk", p], p, f"/nodes/1/{key}", msg)
    fails(["tree", p], p, f"/nodes/1/{key}", msg)
    load_fails(p, f"/nodes/1/{key}", msg)
    check_reports(p)


def test_nan_in_inverse_bind_matrices_and_keys(model):
    def nan_ibm(d):
        d["buffers"][0]["uri"] = _patch_floats(d, 0, [float("nan")])

    p = model(nan_ibm)
    fails(["fk", p, "--skinning"], p, "/accessors/0", "inverse bind matrix 0 holds NaN or infinity")
    load_fails(p, "/accessors/0", "inverse bind matrix 0 holds NaN or infinity", ibm)
    assert invoke("fk", p).exit_code == 0  # the IBMs are not needed for world matrices

    def nan_time(d):
        d["buffers"][0]["uri"] = _patch_floats(d, 1, [0.0, float("nan")])

    p = model(nan_time, name="t.gltf")
    fails(
        ["fk", p, "-a", "0", "--fps", "30"],
        p,
        "/accessors/1",
        "sampler input times hold NaN or infinity",
    )

    def inf_value(d):
        d["buffers"][0]["uri"] = _patch_floats(d, 2, [float("inf")])

    p = model(inf_value, name="v.gltf")
    fails(["fk", p, "-a", "0"], p, "/accessors/2", "sampler output values hold NaN or infinity")
    check_reports(p)


def test_finite_values_that_overflow_in_fk(model):
    p = model(lambda d: [d["nodes"][k].update(scale=[1e200] * 3) for k in (1, 2)])
    fails(["fk", p], p, "/nodes/2", "the world matrix of node 2 'joint1' overflows (not finite)")
    r = invoke("fk", p, "--skin", "0", "-f", "json")
    assert r.exit_code == 2 and "Warning" not in r.output


def test_relative_to_a_singular_node(model):
    p = model(lambda d: d["nodes"][1].update(scale=[0, 0, 0]))
    fails(
        ["fk", p, "--relative-to", "joint0"],
        p,
        "/nodes/1",
        "--relative-to: the world matrix of node 1 is not invertible (zero scale?)",
    )
    assert invoke("fk", p).exit_code == 0


# ------------------------------------------------------------------ graph defects
def test_node_loop(model):
    p = model(
        lambda d: d["nodes"][4].update(children=[1])
    )  # joint3 -> joint0: a cycle below Armature
    fails(
        ["tree", p],
        p,
        "/nodes/4/children/0",
        "node 1 'joint0' already has parent 0; node 4 lists it too",
    )
    q = model(
        lambda d: (d["nodes"][0].pop("children"), d["nodes"][4].update(children=[1])),
        name="loop.gltf",
    )
    fails(["tree", q], q, "/nodes/1", "node 1 'joint0' is part of a node loop")
    fails(["fk", q], q, "/nodes/1", "node 1 'joint0' is part of a node loop")
    load_fails(q, "/nodes/1", "node 1 'joint0' is part of a node loop")
    s = model(lambda d: d["nodes"][2].update(children=[3, 2]), name="self.gltf")
    fails(
        ["tree", s],
        s,
        "/nodes/2/children/1",
        "node 2 'joint1' already has parent 1; node 2 lists it too",
    )
    check_reports(p), check_reports(q), check_reports(s)


def test_two_parents(model):
    p = model(lambda d: d["nodes"][5].update(children=[2]))
    fails(
        ["tree", p],
        p,
        "/nodes/5/children/0",
        "node 2 'joint1' already has parent 1; node 5 lists it too",
    )
    fails(
        ["fk", p, "--scene"],
        p,
        "/nodes/5/children/0",
        "node 2 'joint1' already has parent 1; node 5 lists it too",
    )
    load_fails(
        p, "/nodes/5/children/0", "node 2 'joint1' already has parent 1; node 5 lists it too"
    )
    d = model(lambda d: d["nodes"][1].update(children=[2, 2]), name="dup.gltf")
    fails(
        ["tree", d],
        d,
        "/nodes/1/children/1",
        "node 2 'joint1' already has parent 1; node 1 lists it too",
    )
    check_reports(p)


def test_skin_joints_not_a_tree_still_work(model):
    p = model(lambda d: d["skins"][0].update(joints=[2, 5, 4]))  # joint1, the mesh node, joint3
    r = invoke("tree", p)
    assert r.exit_code == 0, r.output
    assert (
        r.stdout.splitlines()[0]
        == "skin 0 'rig': 3 joints, 4 nodes, depth 3, 2 roots (no common root)"
    )
    r = invoke("fk", p, "--skinning", "-f", "json")
    assert r.exit_code == 0, r.output
    frames = json.loads(r.stdout)["frames"]
    assert [j["node"] for j in frames[0]["joints"]] == [2, 5, 4]
    sk = skelcli.load(p).skeleton(0)
    assert list(sk.parents) == [-1, -1, 0, 2] and len(sk.roots) == 2
    d = model(lambda d: d["skins"][0].update(joints=[1, 1, 2]), name="dup.gltf")  # a joint twice
    assert invoke("fk", d, "--skinning").exit_code == 0
    r = invoke("check", p)
    assert r.exit_code == 1 and "SKIN_NO_COMMON_ROOT" in invoke("check", p, "-f", "json").stdout


# ------------------------------------------------------------------ -o atomicity
def test_output_failure_mid_write_leaves_the_old_file(model, monkeypatch):
    import skelcli.commands.fk.render as output

    p = model()
    out = p.parent / "w.txt"
    out.write_text("previous\n")

    def half(o, *a, **k):
        o.write("frame 0 (partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(output, "fk_table", half)
    r = invoke("fk", p, "-o", out)
    assert (r.exit_code, r.stderr) == (
        2,
        f"skelcli: error: {out}: cannot write: No space left on device\n",
    )
    assert out.read_text() == "previous\n"
    assert sorted(x.name for x in p.parent.iterdir()) == ["m.gltf", "w.txt"]  # no temp file left


def test_output_failure_in_a_real_process_file_size_limit(model):
    """A real write failure (RLIMIT_FSIZE: EFBIG) in a subprocess: the old file stays."""
    p = model()
    out = p.parent / "w.csv"
    out.write_text("previous\n")

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "skelcli",
            "fk",
            str(p),
            "-a",
            "0",
            "--fps",
            "200",
            "-f",
            "csv",
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=limit,
    )
    assert (r.returncode, r.stderr) == (2, f"skelcli: error: {out}: cannot write: File too large\n")
    assert out.read_text() == "previous\n"
    assert sorted(x.name for x in p.parent.iterdir()) == ["m.gltf", "w.csv"]


def test_output_success_replaces_atomically_and_keeps_mode(model):
    p = model()
    out = p.parent / "w.json"
    out.write_text("previous\n")
    os.chmod(out, 0o640)
    r = invoke("tree", p, "--json", "-o", out)
    assert r.exit_code == 0 and r.stdout == ""
    assert json.loads(out.read_text())["hierarchies"][0]["kind"] == "skin"
    assert oct(out.stat().st_mode & 0o777) == oct(0o640)
    new = p.parent / "new.txt"
    old = os.umask(0o022)
    try:
        assert invoke("tree", p, "-o", new).exit_code == 0
    finally:
        os.umask(old)
    assert new.stat().st_mode & 0o777 == 0o644  # not mkstemp's 0600


def test_output_through_a_symlink_keeps_the_link(model):
    p = model()
    target = p.parent / "real.txt"
    target.write_text("old")
    link = p.parent / "link.txt"
    link.symlink_to(target)
    assert invoke("tree", p, "-o", link).exit_code == 0
    assert link.is_symlink() and target.read_text().startswith("skin 0 'rig'")


def test_output_to_a_fifo_is_written_in_place(model):
    import threading

    p = model()
    fifo = p.parent / "pipe"
    os.mkfifo(fifo)
    got = []
    t = threading.Thread(target=lambda: got.append(Path(fifo).read_text()))
    t.start()
    r = invoke("tree", p, "-o", fifo)
    t.join(10)
    assert r.exit_code == 0 and got and got[0].startswith("skin 0")
    assert fifo.is_fifo()


def test_output_refuses_to_overwrite_inputs(tmp_path, model, external):
    p = model()
    before = p.read_bytes()
    for args in (["tree", p, "-o", p], ["fk", p, "-o", p], ["fk", p, "-f", "npy", "-o", p]):
        fails(args, p, "", "refusing to overwrite an input file")
    link = p.parent / "alias.gltf"
    link.symlink_to(p)
    fails(["fk", p, "-o", link], link, "", "refusing to overwrite an input file")
    hard = p.parent / "hard.gltf"
    os.link(p, hard)
    fails(["fk", p, "-o", hard], hard, "", "refusing to overwrite an input file")
    assert p.read_bytes() == before
    pose = p.parent / "pose.json"
    pose.write_text(json.dumps({"model": "m.gltf", "joints": {"joint1": {"euler": [0, 0, 30]}}}))
    fails(["fk", "--pose", pose, "-o", pose], pose, "", "refusing to overwrite an input file")
    folder, doc, binary = external
    (folder / "rig.bin").write_bytes(binary)
    e = folder / "ext.gltf"
    e.write_text(json.dumps(doc))
    bin_before = (folder / "rig.bin").read_bytes()
    fails(
        ["fk", e, "-o", folder / "rig.bin"],
        folder / "rig.bin",
        "",
        "refusing to overwrite an input file",
    )
    assert (folder / "rig.bin").read_bytes() == bin_before
    assert not [x for x in folder.iterdir() if x.name.startswith(".skelcli-")]


def test_output_to_a_directory_or_missing_folder(model, tmp_path):
    p = model()
    fails(["tree", p, "-o", tmp_path], tmp_path, "", "is a directory")
    fails(
        ["tree", p, "-o", tmp_path / "no" / "x.txt"],
        tmp_path / "no" / "x.txt",
        "",
        f"folder {tmp_path / 'no'} does not exist",
    )
    assert not [x for x in tmp_path.iterdir() if x.name.startswith(".skelcli-")]


# ------------------------------------------------------------------ pose files
@pytest.mark.parametrize(
    "raw,ptr,msg",
    [
        (b"[" * 100_000, "", "invalid JSON: nested too deeply"),
        (b"\xff{}", "", "invalid UTF-8 at byte 0"),
        (
            b'{"joints": {"joint1": {"translation": [1e999, 0, 0]}}}',
            "/joints/joint1/translation",
            "expected 3 finite numbers",
        ),
        (
            b'{"joints": {"joint1": {"rotation": [0, 0, 0, 0]}}}',
            "/joints/joint1/rotation",
            "a zero quaternion is not a rotation",
        ),
        (
            b'{"joints": {"joint1": {"translation": [NaN, 0, 0]}}}',
            "/joints/joint1/translation",
            "expected 3 finite numbers",
        ),
        (
            b'{"joints": {"\xc2\xb2": {}}}',
            "/joints/\u00b2",
            "no joint named '\u00b2' in skin 0 'rig'",
        ),
        (b'{"joints": []}', "/joints", "must be an object keyed by joint name or node index"),
        (b"[]", "", "an empty list of poses"),
    ],
)
def test_hostile_pose_files(model, raw, ptr, msg):
    p = model()
    pose = p.parent / "pose.json"
    pose.write_bytes(raw)
    r = invoke("fk", p, "--pose", pose)
    want = f"skelcli: error: {pose}: {ptr}: {msg}\n" if ptr else f"skelcli: error: {pose}: {msg}\n"
    assert (r.exit_code, r.stderr) == (2, want)


# ------------------------------------------------------------------ real processes, --debug
def test_clean_error_in_a_real_process_and_traceback_only_with_debug(model):
    p = model(lambda d: d["skins"][0]["joints"].__setitem__(0, "1"))
    cmd = [sys.executable, "-m", "skelcli", "fk", str(p)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert (r.returncode, r.stdout) == (2, "")
    assert (
        r.stderr
        == f'skelcli: error: {p}: /skins/0/joints/0: expected an index into nodes, got "1"\n'
    )
    r = subprocess.run([*cmd[:3], "--debug", *cmd[3:]], capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "Traceback" in r.stderr and "AssetError" in r.stderr
    env = dict(os.environ, SKELCLI_DEBUG="1")
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env)
    assert "Traceback" in r.stderr


def test_write_errors_on_stdout_in_a_real_process(model):
    p = model()
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        r = subprocess.run(
            [sys.executable, "-m", "skelcli", "tree", str(p)],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            timeout=60,
        )
    assert (r.returncode, r.stderr) == (
        2,
        "skelcli: error: cannot write to standard output: No space left on device\n",
    )
    r = subprocess.run(
        f"{sys.executable} -m skelcli fk {p} -f csv -a 0 --fps 1000 | head -c 10",
        shell=True,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0 and r.stderr == ""  # a closed pipe is quiet


def test_internal_errors_are_one_line(model, monkeypatch):
    """The last resort: a bug shows as one line, exit 2, naming --debug."""
    import skelcli.commands.tree.render as output

    monkeypatch.setattr(output, "tree_lines", lambda *a: 1 / 0)
    p = model()
    r = CliRunner().invoke(cli, ["tree", str(p)])  # not invoke(): this crash is on purpose
    assert (r.exit_code, r.stderr) == (
        2,
        "skelcli: error: internal error: ZeroDivisionError: division by "
        "zero (rerun with --debug for a traceback)\n",
    )


# ------------------------------------------------------------------ check over hostile folders
def test_check_walk_skips_fifos_and_survives_links(model, tmp_path):
    """A FIFO named *.gltf in a checked folder would block forever if opened; links to
    nowhere and link loops are reported or skipped, never followed forever."""
    p = model()
    folder = p.parent
    os.mkfifo(folder / "pipe.gltf")
    (folder / "dangling.gltf").symlink_to(tmp_path / "nowhere.gltf")
    (folder / "sub").mkdir()
    (folder / "sub" / "loop").symlink_to(folder)
    # a real process, so that opening the FIFO would hang the child, not the test run: the
    # timeout only catches that hang (no speed is asserted)
    r = subprocess.run(
        [sys.executable, "-m", "skelcli", "check", str(folder), "-f", "json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 1 and r.stderr == "", r.stderr
    assert_no_crash(r)
    assert "pipe.gltf" not in r.stdout and "dangling.gltf" in r.stdout
    before = p.read_bytes()
    fails(["check", folder, "-o", p], p, "", "refusing to overwrite an input file")
    assert p.read_bytes() == before


def test_json_too_dense_to_parse_is_refused_before_parsing(model, monkeypatch):
    """1 GiB of `{},` would need ~25 GB of Python dicts: refused by counting first."""
    import skelcli.file.document as document

    monkeypatch.setattr(document, "DENSITY_CHECK_BYTES", 1000)
    monkeypatch.setattr(document, "MAX_JSON_CONTAINERS", 5000)
    monkeypatch.setattr(document, "MAX_JSON_VALUES", 20000)
    p = model(raw=b'{"extras": [' + b"{}," * 9999 + b"{}]}")
    fails(
        ["tree", p],
        p,
        "",
        "JSON too dense to parse safely (10,002 objects/arrays, 9,999 values; "
        "limits 5,000 and 20,000)",
    )
    q = model(raw=b'{"extras": [' + b"0," * 30000 + b"0]}", name="q.gltf")
    fails(
        ["tree", q],
        q,
        "",
        "JSON too dense to parse safely (2 objects/arrays, 30,000 values; limits 5,000 and 20,000)",
    )
    assert invoke("tree", model(name="ok.gltf")).exit_code == 0  # a normal file passes


def test_pose_file_with_many_frames_is_bounded(model):
    p = model()
    pose = p.parent / "pose.json"
    pose.write_text(json.dumps([{"joints": {}}] * 300_000))
    r = invoke("fk", p, "--pose", pose)  # refused by counting: 1.2M matrices are never computed
    assert (r.exit_code, r.stderr) == (
        2,
        "skelcli: error: 300,000 frames × 4 nodes is more than 1,000,000 "
        "matrices for text output (--format npy allows more)\n",
    )


def test_integral_floats_are_indices_as_in_json_schema(model):
    """`2.0` is an integer in JSON Schema (the validator accepts it): same result as `2`."""

    def floats(d):
        d["skins"][0]["joints"] = [float(j) for j in d["skins"][0]["joints"]]
        d["nodes"][1]["children"] = [2.0]
        d["scene"] = 0.0
        d["accessors"][0]["count"] = 4.0

    p, q = model(), model(floats, name="f.gltf")
    for args in (["tree", "--json"], ["tree", "--scene"], ["fk", "--skinning", "-f", "json"]):
        a, b = invoke(args[0], p, *args[1:]), invoke(args[0], q, *args[1:])
        assert a.exit_code == b.exit_code == 0, b.output
        assert a.stdout.replace(str(p), "M") == b.stdout.replace(str(q), "M")


def test_skinning_that_overflows(model):
    def huge(d):
        d["nodes"][1]["scale"] = [1e290] * 3  # world finite (1e290), IBM scale 1e38: 1e328
        d["buffers"][0]["uri"] = _patch_floats(d, 0, [1e38, 0, 0, 0, 0, 1e38, 0, 0, 0, 0, 1e38])

    p = model(huge)
    fails(
        ["fk", p, "--skinning"],
        p,
        "/skins/0/joints/0",
        "the skinning matrix world·IBM of joint 0 (node 1) overflows (not finite)",
    )
