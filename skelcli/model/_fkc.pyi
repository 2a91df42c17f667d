"""Types of the optional compiled FK kernel (skelcli/model/_fkc.c); buffers are C-contiguous."""

import numpy as np

def solve(
    world: np.ndarray,
    local: np.ndarray,
    parents: np.ndarray,
    root: np.ndarray | None,
    batch: int,
    n: int,
    /,
) -> None: ...
def compose(
    out: np.ndarray,
    t: np.ndarray,
    r: np.ndarray,
    s: np.ndarray,
    cols: np.ndarray,
    F: int,
    N: int,
    K: int,
    /,
) -> None: ...
def sample(
    times: np.ndarray,
    values: np.ndarray,
    t: np.ndarray,
    out: np.ndarray,
    interp: int,
    rotation: int,
    n: int,
    c: int,
    nt: int,
    /,
) -> None: ...
def mismatch(d: np.ndarray, out: np.ndarray, n: int, /) -> None: ...
def frames(m: np.ndarray, out: np.ndarray, n: int, /) -> None: ...
