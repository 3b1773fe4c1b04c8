"""Level of detail: which levels of a scene's LOD nodes a view draws.

The policy, free of any device code, shared by the rasterizer (which hides the primitives of
the levels not drawn) and the reference ray caster (which skips them), as the view is.

A loader builds every level of every LOD node that has a ``range`` and tags each triangle
with its *branch*: one branch per (LOD record, level child), numbered 0, 1, ... over the
scene; -1 for a triangle under no such LOD.  An LOD inside a level of another LOD names that
level's branch as its parent: it is drawn only while its parent is.

VRML 1.0: the distance d from the viewer to the LOD's ``center`` (in the LOD's local space,
transformed to world space, as a world-space distance) picks level i where
range[i-1] <= d < range[i]; n ranges give n + 1 levels; a level past the last child draws the
last child."""
from bisect import bisect_right
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from ..errors import SceneError


@dataclass(frozen=True)
class Lod:
    """One LOD node where the traversal met it (a DEF'd LOD USE'd in two places is two
    records: their centres differ).

    center: (3,) world position of the node's ``center``; ranges: its ``range``, world units,
    increasing; parent: the branch the node lies in (-1: under no other LOD); branches: the
    branch of each child that was built, in child order (child i: ``branches[i]``)."""
    center: Tuple[float, float, float]
    ranges: Tuple[float, ...]
    parent: int
    branches: Tuple[int, ...]


def check_lods(lods, n_branches_used=0):
    """Raise SceneError unless ``lods`` number their branches 0..B-1 once each, every
    parent is a branch of an earlier LOD, the ranges increase and the centres are finite;
    ``n_branches_used``: one more than the largest branch a primitive names.  Returns B."""
    seen = 0
    for k, lod in enumerate(lods):
        if not isinstance(lod, Lod):
            raise SceneError(f"lods[{k}]: give a clraster.scene.lod.Lod record")
        center = np.asarray(lod.center, np.float64)
        ranges = np.asarray(lod.ranges, np.float64)
        if center.shape != (3,) or not np.isfinite(center).all():
            raise SceneError(f"lods[{k}]: center must be 3 finite numbers")
        if ranges.ndim != 1 or not np.isfinite(ranges).all() or (np.diff(ranges) < 0).any():
            raise SceneError(f"lods[{k}]: ranges must be finite and increasing")
        if tuple(lod.branches) != tuple(range(seen, seen + len(lod.branches))) or \
                not lod.branches:
            raise SceneError(f"lods[{k}]: branches must continue the numbering at {seen}")
        if not -1 <= lod.parent < seen:
            raise SceneError(f"lods[{k}]: parent {lod.parent} is not a branch of an "
                             "earlier LOD (or -1)")
        seen += len(lod.branches)
    if n_branches_used > seen:
        raise SceneError(f"a primitive names branch {n_branches_used - 1}, past the {seen} "
                         "branches of the LODs")
    return seen


def level_child(lod, distance):
    """The child of ``lod`` drawn at ``distance`` (world units) from its centre."""
    return min(bisect_right(lod.ranges, distance), len(lod.branches) - 1)


def select_levels(lods, eye_world):
    """Per LOD, the child a viewer at ``eye_world`` (world position) draws, or -1 when the
    LOD lies in a level that is not drawn: a tuple (hashable: renderers cache per value);
    () for a scene without LODs."""
    if not lods:
        return ()
    eye = np.asarray(eye_world, np.float64).reshape(3)
    distances = np.linalg.norm(eye - np.array([lod.center for lod in lods], np.float64),
                               axis=1).tolist()
    active = set()
    out = []
    for lod, distance in zip(lods, distances):
        if lod.parent >= 0 and lod.parent not in active:
            out.append(-1)
            continue
        child = level_child(lod, distance)
        active.add(lod.branches[child])
        out.append(child)
    return tuple(out)


def active_branches(lods, levels):
    """(B,) bool: the branches drawn under ``levels`` (as :func:`select_levels` gives)."""
    active = np.zeros(sum(len(lod.branches) for lod in lods), bool)
    for lod, child in zip(lods, levels):
        if child >= 0:
            active[lod.branches[child]] = True
    return active


def hidden_primitives(branch_of, lods, levels):
    """(N,) bool: the primitives not drawn under ``levels``, given each primitive's branch
    ``branch_of`` (N,) int (-1: under no LOD).  Any primitive kind works: a renderer that
    appends other primitives after the triangles passes their branches concatenated."""
    branch_of = np.asarray(branch_of)
    if not levels:
        return np.zeros(len(branch_of), bool)
    active = active_branches(lods, levels)
    tagged = branch_of >= 0
    hidden = np.zeros(len(branch_of), bool)
    hidden[tagged] = ~active[branch_of[tagged]]
    return hidden
