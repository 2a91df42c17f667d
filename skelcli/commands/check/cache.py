"""The result cache of ``skelcli check`` (as ruff keeps one): the findings of a file, stored under
a key made of its content and of everything else they depend on, so a run over unchanged files
reads them back instead of linting again.

Key. ``blake2b`` of (the cache's schema, skelcli's version and its modules' sizes and modification
times, the kernels in use, numpy's version, a canonical JSON of the effective
options and configuration: ``Options`` plus the rule selection, ignores, severities and per-path
ignores, the file's absolute path) and of the file's bytes. An entry also lists what the lint
read or resolved besides the file: every external buffer (its URI, the byte count read and the
hash of those bytes, or the error reading it gave) and every image URI (where it resolves, or
the refusal). A lookup re-reads and re-hashes each of them; any difference is a miss. So a
changed file is re-checked whatever its modification time, and no option reuses results made
under another. The hashes are of the bytes the lint itself read (``Document`` records them).

Store. One small JSON file per entry in ``<dir>/v1/``, written to a temporary file in the same
folder and renamed over the entry (``os.replace``): a concurrent run reads the old entry, the new
one or none, never half of one. ``<dir>/.gitignore`` (``*``) keeps it out of version control. A
corrupt, truncated or foreign entry is a miss (and rewritten); an unusable folder turns the cache
off for the run. Never an error.

Bound. At most ``MAX_ENTRIES`` entries (``SKELCLI_CACHE_MAX_ENTRIES``): after a run that wrote
entries, the oldest (by modification time; a hit refreshes an entry older than a day) are removed
down to 90 % of the bound, and temporary files older than an hour are removed.

Nothing here imports numpy: a run whose files all hit never loads the linter.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ... import __version__
from ...errors import AssetError
from .findings import Finding, Options

SCHEMA = 2
DEFAULT_DIR = ".skelcli_cache"
MAX_ENTRIES = 20_000
REFRESH_AFTER = 86_400  # seconds: a hit on an entry older than this refreshes its mtime (LRU order)
STALE_TMP = 3_600
CHUNK = 1 << 20


def file_digest(path: str) -> str | None:
    """The hash of a file's bytes, or None when it cannot be read (no cache then)."""
    try:
        if not os.path.isfile(path):
            return None  # a FIFO or device (opening it could block): never cached
        h = hashlib.blake2b(digest_size=20)
        with open(path, "rb") as f:
            while chunk := f.read(CHUNK):
                h.update(chunk)
        return h.hexdigest()
    except OSError:
        return None


def settings_key(opts: Options, settings) -> dict:
    """What besides the bytes decides the findings reported: canonical, JSON-ready."""
    return {
        "options": asdict(opts),
        "select": sorted(settings.select),
        "ignore": sorted(settings.ignore),
        "severity": dict(sorted(settings.severity.items())),
        "per_path_ignores": {k: sorted(v) for k, v in sorted(settings.per_path_ignores.items())},
        "root": str(settings.root),
        # a --map file decides the humanoid findings: its bytes count like the asset's
        "map": file_digest(opts.map_file) if opts.map_file else None,
    }


def environment() -> dict:
    """What else can change a finding's text: the kernels (compiled or numpy agree to rounding,
    not bit for bit), numpy's version, and whether the Draco decoder is installed. Found
    without importing numpy."""
    import importlib.util

    out: dict[str, Any] = {"no_ext": os.environ.get("SKELCLI_NO_EXT", ""), "code": _code()}
    for name, probe in (("numpy", "version.py"), ("DracoPy", None)):
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        origin = spec.origin if spec is not None else None
        out[name] = origin
        if origin and probe:
            with contextlib.suppress(OSError):
                out[name] = file_digest(os.path.join(os.path.dirname(origin), probe)) or origin
    return out


def _code() -> str:
    """skelcli's own modules (names, sizes, modification times): a checkout whose code changed
    under the same version number does not reuse findings of the old code."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    h = hashlib.blake2b(digest_size=16)
    for d, dirs, files in os.walk(root):
        dirs[:] = sorted(x for x in dirs if x != "__pycache__")
        for f in sorted(files):
            if f.endswith((".py", ".so", ".pyd", ".json")):
                try:
                    st = os.stat(os.path.join(d, f))
                except OSError:
                    continue
                h.update(
                    f"{os.path.relpath(os.path.join(d, f), root)}:{st.st_size}:{st.st_mtime_ns}\n".encode()
                )
    return h.hexdigest()


# ------------------------------------------------------------------ what a lint read besides the file
def dependencies(doc, rec) -> list[list]:
    """The external inputs of one lint (after it ran): buffers read, image URIs resolved."""
    deps: list[list] = [["read", uri, n, fp] for uri, n, fp in rec.reads]
    images = doc.json.get("images") if doc is not None else None
    for img in images if isinstance(images, list) else []:
        uri = img.get("uri") if isinstance(img, dict) else None
        if isinstance(uri, str) and not uri.startswith("data:"):
            deps.append(["resolve", uri, _resolved(uri, doc.folder, doc.allow_outside)])
    return deps


def _resolved(uri: str, folder: Path, allow_outside: bool) -> str:
    from ...file.document import resolve_uri

    try:
        return "ok:" + str(resolve_uri(uri, "", folder, allow_outside))
    except AssetError as e:
        return "error:" + e.message


def _dep_holds(dep: list, folder: Path, allow_outside: bool) -> bool:
    kind = dep[0]
    if kind == "read":
        _, uri, n, digest = dep
        return read_fingerprint(uri, folder, allow_outside, n) == digest
    if kind == "resolve":
        _, uri, outcome = dep
        return _resolved(uri, folder, allow_outside) == outcome
    return False


def read_fingerprint(uri: str, folder: Path, allow_outside: bool, n: int) -> str:
    """What reading ``n`` bytes of ``uri`` gives: the hash of the bytes, or the error."""
    from ...file.document import digest, read_uri_bytes

    try:
        return digest(read_uri_bytes(uri, "", folder, allow_outside, n))
    except AssetError as e:
        return "error:" + e.message


# ------------------------------------------------------------------ the store
class Cache:
    """Findings per file under ``folder``; see the module docstring."""

    def __init__(
        self, folder: str | os.PathLike, opts: Options, settings, max_entries: int | None = None
    ):
        self.root = Path(folder)
        self.dir = self.root / f"v{SCHEMA}"
        self.opts = opts
        self.meta = json.dumps(
            {
                "schema": SCHEMA,
                "skelcli": __version__,
                "env": environment(),
                **settings_key(opts, settings),
            },
            sort_keys=True,
            separators=(",", ":"),
        )
        env = os.environ.get("SKELCLI_CACHE_MAX_ENTRIES")
        self.max_entries = max_entries or (
            int(env) if env and env.isdigit() and int(env) > 0 else MAX_ENTRIES
        )
        self.enabled = self._prepare()
        self.written = 0

    def _prepare(self) -> bool:
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            ignore = self.root / ".gitignore"
            if not ignore.exists():
                _atomic_write(ignore, "# written by skelcli check: its result cache\n*\n")
            return os.access(self.dir, os.W_OK)
        except OSError:
            return False

    def key(self, path: str, digest: str) -> str:
        h = hashlib.blake2b(digest_size=20)
        h.update(self.meta.encode())
        h.update(b"\0" + os.path.abspath(path).encode("utf-8", "surrogateescape") + b"\0")
        h.update(digest.encode())
        return h.hexdigest()

    def entry(self, key: str) -> Path:
        return self.dir / f"{key}.json"

    def lookup(self, path: str) -> tuple[str | None, list[Finding] | None]:
        """(the file's digest, its cached findings or None). Digest None: not cacheable."""
        digest = file_digest(path)
        if digest is None or not self.enabled:
            return digest, None
        p = self.entry(self.key(path, digest))
        try:
            with open(p, "rb") as f:
                mtime = os.fstat(f.fileno()).st_mtime
                data = json.loads(f.read())
            if data.get("digest") != digest:
                return digest, None
            deps = data["deps"]
            if (
                deps
            ):  # the folder resolved only for a file that reads others (an lstat per component)
                folder = Path(path).resolve().parent
                if not all(_dep_holds(d, folder, self.opts.allow_outside) for d in deps):
                    return digest, None
            found = [
                Finding(c, s, ptr, msg, gv, mag, tuple(related))
                for c, s, ptr, msg, gv, mag, related in data["findings"]
            ]
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return digest, None  # absent, corrupt, truncated or foreign: a miss
        if time.time() - mtime > REFRESH_AFTER:
            with contextlib.suppress(OSError):
                os.utime(p)
        return digest, found

    def store(self, path: str, digest: str, deps: list | None, findings: list[Finding]) -> None:
        """Write one entry (``digest``: of the bytes the lint read); never raises."""
        if not self.enabled:
            return
        body = json.dumps(
            {
                "digest": digest,
                "deps": deps,
                "findings": [
                    [
                        f.code,
                        f.severity,
                        f.pointer,
                        f.message,
                        f.gltf_validator,
                        f.magnitude,
                        f.related_nodes,
                    ]
                    for f in findings
                ],
            },
            separators=(",", ":"),
        )
        try:
            _atomic_write(self.entry(self.key(path, digest)), body)
            self.written += 1
        except (OSError, ValueError):
            pass

    def prune(self) -> None:
        """Keep at most ``max_entries`` entries (oldest first out); drop stale temporary files."""
        try:
            now, entries = time.time(), []
            with os.scandir(self.dir) as it:
                for e in it:
                    try:
                        mtime = e.stat().st_mtime
                    except OSError:
                        continue
                    if e.name.startswith(".tmp"):
                        if now - mtime > STALE_TMP:
                            _unlink(e.path)
                    elif e.name.endswith(".json"):
                        entries.append((mtime, e.path))
            if len(entries) > self.max_entries:
                entries.sort()
                for _, p in entries[: len(entries) - int(self.max_entries * 0.9)]:
                    _unlink(p)
        except OSError:
            pass


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.parent / f".tmp-{os.getpid()}-{os.urandom(4).hex()}-{path.name}"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        _unlink(str(tmp))
        raise


def _unlink(p: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(p)


def folder_for(cache_dir: str | None) -> str:
    """``--cache-dir``, else ``SKELCLI_CACHE_DIR``, else ``.skelcli_cache`` of the current directory."""
    return cache_dir or os.environ.get("SKELCLI_CACHE_DIR") or DEFAULT_DIR
