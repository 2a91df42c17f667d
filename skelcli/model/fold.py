"""Fold a glTF node hierarchy onto its joints: rigid joint-local transforms per frame.

BVH (and any joints-only format) has no room for non-joint nodes or scale; this keeps
every joint's world position exact and its world rotation's rigid part.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from skelcli.model.rotations import matrix_to_quat, rigid_rotation

__all__ = ["fold_nonjoint"]


def fold_nonjoint(
    parents: Sequence[int] | np.ndarray,
    local: np.ndarray,
    joint_mask: Sequence[bool] | np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Joints-only rigid local transforms from a full node hierarchy.

    ``local (..., M, 4, 4)`` are node local matrices (any scale/shear); returns
    ``(joints (J,), joint_parents (J,), rotations (..., J, 4), translations (..., J, 3))``
    with ``joint_parents`` indexing ``joints`` (-1: no joint ancestor, relative to the
    scene).  Each joint keeps its full-FK world position exactly and the rotation part
    (polar factor) of its world matrix: ``local_j = inverse(rigid world(parent joint)) *
    rigid world(j)``.  Scale is thereby absorbed into the children's translations, so
    scaled clips need position channels on those joints.
    """
    par = [int(p) for p in parents]
    m = len(par)
    mats = np.asarray(local, dtype=float)
    mask = np.asarray(joint_mask, dtype=bool)
    if mats.shape[-3:] != (m, 4, 4) or mask.shape != (m,):
        raise ValueError(f"local must be (..., {m}, 4, 4) and joint_mask ({m},)")
    world = np.empty_like(mats)
    done = np.zeros(m, dtype=bool)
    for i in range(m):  # iterative FK in any node order
        path, k = [], i
        while k >= 0 and not done[k]:
            if k in path:
                raise ValueError("node parents contain a cycle")
            path.append(k)
            k = par[k]
        for k in reversed(path):
            p = par[k]
            world[..., k, :, :] = (
                mats[..., k, :, :] if p < 0 else world[..., p, :, :] @ mats[..., k, :, :]
            )
            done[k] = True
    if not np.all(np.isfinite(world)):  # (LAPACK's SVD may never return on NaN)
        raise ValueError("a world transform overflows or is not finite")
    joints = np.flatnonzero(mask)
    slot = {int(j): s for s, j in enumerate(joints)}
    jpar = []
    for j in joints:
        p = par[j]
        while p >= 0 and not mask[p]:
            p = par[p]
        jpar.append(slot[p] if p >= 0 else -1)
    wj = world[..., joints, :, :]
    rw = rigid_rotation(wj[..., :3, :3])
    pw = wj[..., :3, 3]  # (index split by a slice would move the joint axis first)
    jp = np.array(jpar, dtype=int)
    has = jp >= 0
    rp = np.where(has[:, None, None], rw[..., np.maximum(jp, 0), :, :], np.eye(3))
    pp = np.where(has[:, None], pw[..., np.maximum(jp, 0), :], 0.0)
    rpt = np.swapaxes(rp, -1, -2)
    rot = matrix_to_quat(rpt @ rw)
    trans = (rpt @ (pw - pp)[..., None])[..., 0]
    return joints, jp, rot, trans
