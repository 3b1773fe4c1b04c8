"""How bindings pick a corner's normal or texture coordinate (scene/bindings.py), for one
shape and for several at once, against the spec's rules written out per corner."""
import numpy as np
import pytest

from clraster.scene.bindings import (BY_ENTRY_INDEX, BY_FACE, BY_FACE_INDEX, BY_FIRST,
                                     BY_VERTEX, corner_indices, index_given, index_list,
                                     material_mode, normal_mode)


@pytest.mark.parametrize("values, given", [([], False), ([-1], False), ([0], True),
                                           ([-1, 2], True), ([3, 1], True), ([-5], False)])
def test_an_index_list_is_given_unless_empty_or_a_lone_negative(values, given):
    fields = {"normalIndex": np.array(values, np.int64)}
    idx, is_given = index_list(fields, "normalIndex")
    assert idx.tolist() == values and is_given == given
    absent, is_given = index_list({}, "normalIndex")        # the field's default
    assert absent.tolist() == [-1] and is_given is False


NORMAL_MODES = [
    ("DEFAULT", False, BY_VERTEX), ("DEFAULT", True, BY_ENTRY_INDEX),
    ("PER_VERTEX_INDEXED", True, BY_ENTRY_INDEX), ("PER_VERTEX", True, BY_VERTEX),
    ("PER_FACE", True, BY_FACE), ("PER_PART", False, BY_FACE),
    ("PER_FACE_INDEXED", True, BY_FACE_INDEX), ("PER_PART_INDEXED", False, BY_FACE),
    ("OVERALL", True, BY_FIRST)]
# an _INDEXED material binding without its index takes the first entry (a normal binding
# takes the face or vertex instead)
MATERIAL_MODES = [
    ("DEFAULT", True, BY_FIRST), ("OVERALL", True, BY_FIRST),
    ("PER_FACE", True, BY_FACE), ("PER_PART", False, BY_FACE),
    ("PER_FACE_INDEXED", True, BY_FACE_INDEX), ("PER_PART_INDEXED", False, BY_FIRST),
    ("PER_VERTEX", True, BY_VERTEX), ("PER_VERTEX_INDEXED", True, BY_ENTRY_INDEX),
    ("PER_VERTEX_INDEXED", False, BY_FIRST)]


@pytest.mark.parametrize("mode_of, binding, indexed, mode",
                         [(normal_mode, *m) for m in NORMAL_MODES]
                         + [(material_mode, *m) for m in MATERIAL_MODES])
def test_binding_modes(mode_of, binding, indexed, mode):
    assert mode_of(binding, indexed) == mode


def per_corner(mode, tris, tri_c, faces, index):
    """The rule for one shape, corner by corner."""
    out = np.zeros_like(tris)
    for t in range(len(tris)):
        for k in range(3):
            out[t, k] = {BY_VERTEX: tris[t, k],
                         BY_ENTRY_INDEX: index[min(tri_c[t, k], len(index) - 1)],
                         BY_FACE: faces[t],
                         BY_FACE_INDEX: index[min(faces[t], len(index) - 1)],
                         BY_FIRST: 0}[mode]
    return out


@pytest.mark.parametrize("seed", range(20))
def test_shapes_at_once_pick_what_each_picks_alone(seed):
    rng = np.random.default_rng(seed)
    shapes = []
    for _ in range(int(rng.integers(1, 6))):
        n = int(rng.integers(1, 6))
        shapes.append((int(rng.integers(0, 5)), rng.integers(0, 8, (n, 3)),
                       rng.integers(0, 20, (n, 3)), rng.integers(0, 4, n),
                       rng.integers(0, 9, int(rng.integers(1, 7)))))
    alone = [corner_indices(m, len(t), t, c, f, i, 0, len(i)) for m, t, c, f, i in shapes]
    for (m, t, c, f, i), got in zip(shapes, alone):
        assert np.array_equal(got, per_corner(m, t, c, f, i))
    lengths = [len(t) for _, t, _, _, _ in shapes]
    index = np.concatenate([i for *_, i in shapes])
    at = np.cumsum([0] + [len(i) for *_, i in shapes])[:-1]
    n_index = np.array([len(i) for *_, i in shapes])
    rec = np.repeat(np.arange(len(shapes)), lengths)
    together = corner_indices(np.repeat([m for m, *_ in shapes], lengths), len(rec),
                              np.concatenate([t for _, t, _, _, _ in shapes]),
                              np.concatenate([c for _, _, c, _, _ in shapes]),
                              np.concatenate([f for _, _, _, f, _ in shapes]),
                              index, at[rec], n_index[rec])
    assert np.array_equal(together, np.concatenate(alone))


def test_index_given_for_many_lists_at_once():
    lengths = np.array([0, 1, 1, 2, 3])
    firsts = np.array([7, -1, 0, -1, 5])
    assert index_given(lengths, firsts).tolist() == [False, False, True, True, True]
