"""EXT_meshopt_compression decoding throughput (issue 9): skelcli's pure numpy/Python decoder,
its compiled path (skelcli.file._meshopt) and meshoptimizer's own decoder (npm, WebAssembly SIMD),
on the same ~50k-vertex streams encoded by meshoptimizer.

    python benchmarks/meshopt_bench.py            # needs node; TOOLS as for fixtures/compressed/build.sh

MB/s = decoded bytes / best of N runs (in-process timers on both sides). Also checks that every
path gives meshoptimizer's bytes.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
from skelcli.file import meshopt  # noqa: E402

DATA = HERE / "_data" / "meshopt"


def best(fn, runs: int) -> float:
    t = float("inf")
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        t = min(t, time.perf_counter() - t0)
    return t


def main() -> None:
    tools = os.environ.get("TOOLS", "/tmp/tools")
    subprocess.run(["node", str(HERE / "meshopt_bench.mjs"), str(DATA), tools], check=True)
    meta = json.loads((DATA / "streams.json").read_text())
    print(
        f"{'stream':15} {'decoded':>9} {'pure MB/s':>10} {'C MB/s':>8} {'npm MB/s':>9}  same bytes"
    )
    for name, m in meta.items():
        enc = (DATA / f"{name}.bin").read_bytes()
        ref = (DATA / f"{name}.npm.raw").read_bytes()
        args = (enc, m["count"], m["byteStride"], m["mode"], m["filter"])
        size = m["count"] * m["byteStride"]
        pure = meshopt.decode_view(*args, pure=True)
        t_pure = best(lambda a=args: meshopt.decode_view(*a, pure=True), 5)
        row = [f"{name:15}", f"{size / 1e6:7.2f}MB", f"{size / t_pure / 1e6:10.1f}"]
        same = [pure == ref]
        if meshopt._fast is not None:
            fast = meshopt.decode_view(*args)
            same.append(fast == pure)
            row.append(f"{size / best(lambda a=args: meshopt.decode_view(*a), 30) / 1e6:8.1f}")
        else:
            row.append(f"{'-':>8}")
        row.append(f"{size / m['npm_seconds'] / 1e6:9.1f}")
        print(" ".join(row), " ", all(same))


if __name__ == "__main__":
    main()
