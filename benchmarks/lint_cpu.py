"""CPU time per file of the linter (issue 17), in one process: steadier than wall time on a
shared machine, and without the start-up of Python and numpy.

    python benchmarks/lint_cpu.py [ROUNDS]     # default 3; ../shared/corpus/models/*/*.gltf

Each file is linted once to warm up (imports, first-call costs), then ROUNDS times; the
figure is the smallest ``time.process_time`` of one ``lint_file`` call (the run least
disturbed by other work). To compare two checkouts, run it under each with
``PYTHONPATH=<checkout>`` from outside both, interleaved.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

CORPUS = Path(__file__).resolve().parent.parent.parent / "shared" / "corpus" / "models"


def main(rounds: int = 3) -> None:
    from skelcli.commands.check.lint import lint_file

    files = sorted(str(p) for p in CORPUS.glob("*/*.gltf"))
    for f in files:
        lint_file(f)
    best = {f: float("inf") for f in files}
    for _ in range(rounds):
        for f in files:
            t0 = time.process_time()
            lint_file(f)
            best[f] = min(best[f], time.process_time() - t0)
    for f in files:
        print(f"{Path(f).name:40s} {best[f] * 1e3:7.2f} ms")
    print(f"{'mean':40s} {sum(best.values()) / len(files) * 1e3:7.2f} ms")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
