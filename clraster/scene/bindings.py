"""How VRML 1.0 bindings pick the entry of a per-corner list (a normal, a texture
coordinate) for each corner of a face set, for one shape or for the shapes of a batch at
once, and when an index list (normalIndex, textureCoordIndex, materialIndex) is given: an
empty list or a lone -1 is the field's default, no index."""
import numpy as np

_NO_INDEX = np.array([-1], np.int64)


def index_list(fields, name):
    """(the field's int64 index list, whether it is given: not empty, not a lone -1)."""
    idx = np.asarray(fields.get(name, _NO_INDEX), np.int64).reshape(-1)
    return idx, bool(index_given(len(idx), idx[0] if len(idx) else 0))


#: how a binding picks each corner's entry (see normal_mode): by the corner's
#: coordinate index, by its coordIndex entry through normalIndex, by its face number, by
#: its face through normalIndex, or the first entry for all
BY_VERTEX, BY_ENTRY_INDEX, BY_FACE, BY_FACE_INDEX, BY_FIRST = range(5)


def normal_mode(binding, indexed):
    """The way (BY_*) a shape of NormalBinding ``binding`` picks its normals; ``indexed``:
    whether it gives a normalIndex (see index_given)."""
    if binding in ("DEFAULT", "PER_VERTEX_INDEXED"):
        return BY_ENTRY_INDEX if indexed else BY_VERTEX
    if binding == "PER_VERTEX":
        return BY_VERTEX
    if binding in ("PER_FACE", "PER_PART"):
        return BY_FACE
    if binding in ("PER_FACE_INDEXED", "PER_PART_INDEXED"):
        return BY_FACE_INDEX if indexed else BY_FACE
    return BY_FIRST                                 # OVERALL


def material_mode(binding, indexed):
    """The way (BY_*) a face set of MaterialBinding ``binding`` picks its corners' Material
    entries; ``indexed``: whether it gives a materialIndex.  Unlike normals, an _INDEXED
    binding without an index takes the first entry."""
    if binding in ("PER_FACE", "PER_PART"):
        return BY_FACE
    if binding in ("PER_FACE_INDEXED", "PER_PART_INDEXED"):
        return BY_FACE_INDEX if indexed else BY_FIRST
    if binding == "PER_VERTEX":
        return BY_VERTEX
    if binding == "PER_VERTEX_INDEXED":
        return BY_ENTRY_INDEX if indexed else BY_FIRST
    return BY_FIRST                                 # OVERALL, DEFAULT


def index_given(lengths, firsts):
    """Whether index lists of ``lengths`` whose first entries are ``firsts`` (anything
    where a list is empty) are given: an empty list or a lone -1 is the field's default,
    no index."""
    return (lengths > 1) | ((lengths == 1) & (firsts >= 0))


def corner_indices(modes, n_tris, tris, tri_c, faces, index, index_at, index_len):
    """(T, 3) int64: the normal (or texture coordinate: BY_VERTEX or BY_ENTRY_INDEX) each
    corner takes, ``modes`` one normal_mode or one per triangle; ``tris``, ``tri_c`` and
    ``faces``: the triangles' coordinate indices, coordIndex entries and face numbers, each
    counted within its shape (None where no mode needs them); ``index``: the index
    lists (of several shapes: joined), a triangle's from ``index_at`` (``index_len``
    entries; scalars or one per triangle).  An entry or face past the end of its list
    takes the last entry."""
    sel = np.zeros((n_tris, 3), np.int64)
    for mode in ((modes,) if np.ndim(modes) == 0 else np.unique(modes).tolist()):
        rows = slice(None) if np.ndim(modes) == 0 else np.flatnonzero(modes == mode)
        at = index_at if np.ndim(index_at) == 0 else index_at[rows]
        last = (index_len if np.ndim(index_len) == 0 else index_len[rows]) - 1
        if mode == BY_VERTEX:
            sel[rows] = tris[rows]
        elif mode == BY_ENTRY_INDEX:
            sel[rows] = index[np.minimum(tri_c[rows], np.reshape(last, (-1, 1))
                                         if np.ndim(last) else last)
                              + (np.reshape(at, (-1, 1)) if np.ndim(at) else at)]
        elif mode == BY_FACE:
            sel[rows] = faces[rows][:, None]
        elif mode == BY_FACE_INDEX:
            sel[rows] = index[np.minimum(faces[rows], last) + at][:, None]
    return sel
