"""VRML 1.0 semantics: traverse the node tree with the spec's state and flatten it into a
:class:`Scene` of world-space triangles.

State slots (Coordinate3, Normal, TextureCoordinate2, Material, bindings, ShapeHints,
Texture2) are replaced by each node of their kind; the transformation and texture matrices
and the active lights accumulate.  Separator (and WWWAnchor, WWWInline) saves and restores all
of it, lights included, so a light lights only what follows it inside its Separator.  The
traversal is iterative: deep files cannot overflow the stack.

Cost.  The traversal only records each shape with its state, copied on write: one state
object serves the shapes and saved states (Separator) that see it unchanged, and a node that
changes it changes a shallow copy (matrices are replaced, never changed in place, so copies
share them).  A group's nodes are visited by one frame per group, and states that differ
only in their material and coordinates share a group number (``_State.group``), so the batch
reads every other state value once per group.  :meth:`Builder.scene` then does the numeric
work in batches: the face sets -- the small shapes exporters write by the thousand, textured
or not, their normals given or not -- are joined and triangulated in one call, their given
normals and texture coordinates picked by their bindings for all at once (a product with a
transform that is not the identity shape by shape, as its rounding depends on the array),
crease normals are computed once over every shape whose normals are generated (creased
corners summed per vertex degree in contiguous blocks, a vertex of one face without the
pairwise passes), and vertices are shared in one pass: the corner normals give each corner
its first corner of the same position and normal, and only corners whose material or texture
coordinate differs from that corner's are hashed (grouped by position where normals are
given).  Shapes never share positions, and every sum and threshold runs per vertex in the
same order as for a shape alone, so the arrays are bit for bit those of building shape by
shape.  The materials of the batch are read as one block: the Material nodes' first entries
in a (nodes, 14) array, checked at once, and numbered in the traversal's order (the batch's
shapes before each other shape get theirs before it); nodes whose values need a warning are
made one by one, as for a shape alone.  Per shape the Python work is a record and a few
C-level maps over the shapes' fields.  Primitives (Cube, Sphere, Cone, Cylinder) go in
groups that share their kind and parts, which of their triangles share a material, texture,
lights and winding, whatever their sizes, material numbers and transforms: one stacked
matrix product a group.

Instancing.  A face set of at least ``INSTANCE_MIN_CORNERS`` coordIndex entries reached more
than once (DEF/USE) under the same state (the cache key: the node, its Coordinate3, Normal
and TextureCoordinate2 arrays, bindings, ShapeHints, Material node, texture and texture
matrix; never the transform) is triangulated and normalled once, in object space, and each
use transforms the result: positions by the matrix, normals by its inverse transpose, the
winding reversed for a mirror.  This is done only where the use's linear part is a
similarity (rotation, mirror, uniform scale), which keeps angles and convexity, so the
triangles and crease decisions are those of a world-space build and positions and normals
differ from it in rounding only.  Under a non-uniform scale a use is built in its world
space like any other shape (creases could differ there), and so are smaller shapes: in the
batch their rebuild is cheap, and it gives them bit for bit the arrays of a shape written
out in place.

LOD.  An LOD with a range has every level built (n ranges: n + 1 levels, at most one per
child), each from the state the LOD is met in, and its shapes' triangles tagged with the
level's branch (scene/lod.py; an LOD USE'd twice is two records); each view draws the levels
its distance picks.  The state the first level leaves goes on after the LOD, as when that
level alone is drawn.  Without a range, the first level alone is built, as a Group.

Budgets (:class:`clraster.limits.LoadLimits`).  Before traversing, one memoised pass over
the node graph (every distinct node once, inline files once) bounds the expanded tree's
triangles and nodes, so files that double a DEF/USE or an inline forty times are refused at
once with a :class:`BudgetError`; the traversal also counts as it goes.

Values.  Numbers a node gives are checked before use: a camera or light with a value that
is not finite (NaN, or infinite after the transforms above it) is dropped with a warning,
colours and factors outside the spec's range are clamped, a primitive with a size that is
not positive draws nothing, and coordinates that are not finite or past
:data:`clraster.math3d.MAX_COORDINATE` drop their triangles, each with a warning naming file
and line.  numpy's floating-point warnings are silenced here: the conditions are tested."""
import bisect
import itertools
import operator
from typing import NamedTuple
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import math3d
from ..errors import BudgetError, ClrasterError, quote
from ..limits import DEFAULT_LIMITS
from .files import FileRefused, is_url, resolve_reference
from .cameras import OrthographicCamera, PerspectiveCamera, axis_angle_from_matrix
from .lod import Lod
from .model import DirectionalLight, Material, PointLight, Scene, SpotLight, Texture
from .bindings import (BY_ENTRY_INDEX, BY_FACE, BY_FACE_INDEX, BY_VERTEX, corner_indices,
                       index_given, index_list, material_mode, normal_mode)
from .normals import crease_vertices, stable_order
from .primitives import cone, cube, cylinder, max_triangles, sphere
from . import collector, text
from .textures import TextureLoadError, load_image, sfimage_to_rgba
from .triangulate import triangulate
from .line_sets import LineSetBuilder, join_lines_points, line_point_bound

MAX_SCOPED_LIGHTS = 32          # bits of Scene.triangle_lights
#: coordIndex entries from which a face set USE'd under the same state is built once and
#: transformed per use (see the module docstring)
INSTANCE_MIN_CORNERS = 10_000

_GROUPS = frozenset(("Separator", "WWWAnchor", "Group", "TransformSeparator"))
_TRANSFORMS = frozenset(("Transform", "Translation", "Rotation", "Scale", "MatrixTransform"))
_PRIMITIVES = frozenset(("Cube", "Sphere", "Cone", "Cylinder"))
_DEFAULT_COORD_INDEX = np.array([0], np.int64)
_ZERO_RGB = (0.0, 0.0, 0.0)
#: coordIndex length from which a face set's triangle bound counts every face exactly
_EXACT_BOUND_CORNERS = 256
_NO_INDEX = np.array([-1], np.int64)
_INT64, _FLOAT64 = np.dtype(np.int64), np.dtype(np.float64)
_FIELDS, _TYPE, _IS_A = (operator.attrgetter(name) for name in ("fields", "type", "is_a"))
_COORDS = operator.attrgetter("coords")
_CHUNK, _NODE, _STATE = (operator.itemgetter(i) for i in range(3))  # of (chunk, node, state)
#: a Material node's fields as Builder.material_id reads them (name, values per entry), and
#: their defaults in that order (ambient, diffuse, specular, emissive, shininess,
#: transparency)
_MATERIAL_FIELDS = (("ambientColor", 3), ("diffuseColor", 3), ("specularColor", 3),
                    ("emissiveColor", 3), ("shininess", 1), ("transparency", 1))
_MATERIAL_DEFAULTS = np.array([0.2] * 3 + [0.8] * 3 + [0.0] * 6 + [0.2, 0.0])
#: where each of those fields starts in a row of the defaults' layout
_MATERIAL_COLUMNS = tuple(itertools.accumulate((w for _, w in _MATERIAL_FIELDS[:-1]),
                                               initial=0))
#: each of those fields' default as the parser gives one entry: (1, 3) colours, (1,) factors
_MATERIAL_ENTRIES = {name: _MATERIAL_DEFAULTS[col:col + width].reshape((1, 3) if width == 3
                                                                         else (1,))
                     for (name, width), col in zip(_MATERIAL_FIELDS, _MATERIAL_COLUMNS)}
_DTYPE, _NBYTES = operator.attrgetter("dtype"), operator.attrgetter("nbytes")
#: triangles per slice where a big shape's arrays are converted a slice at a time
_ROWS_PER_SLICE = 1 << 16


@dataclass
class _State:
    matrix: np.ndarray
    coords: np.ndarray
    normals: np.ndarray = None
    normal_binding: str = "DEFAULT"
    material: object = None                  # the Material Node
    material_binding: str = "OVERALL"
    vertex_ordering: str = "UNKNOWN_ORDERING"
    shape_type: str = "UNKNOWN_SHAPE_TYPE"
    crease_angle: float = 0.5
    texture: int = -1                        # index into the builder's textures, -1 none
    tex_coords: np.ndarray = None
    tex_matrix: np.ndarray = None
    lights: tuple = ()
    identity: bool = True                    # matrix is the identity (no transform above)
    font_style: object = None                # the FontStyle Node (None: its defaults)
    branch: int = -1                         # LOD branch of the shapes (scene/lod.py), -1 none
    #: the walk's number for the values but material and coords: states of one group
    #: differ in those two only (the walk gives a state a new group for any other change)
    group: int = 0

    def copy(self):
        """A snapshot: matrices are replaced by the traversal, never changed in place, so
        a shallow copy keeps this state as it is."""
        new = _State.__new__(_State)
        new.__dict__ = self.__dict__.copy()
        return new


#: the numbers of _State.group, unique in the process (0: the walk's first state)
_STATE_GROUPS = itertools.count(1)
_GROUP, _DTYPE_NDIM = operator.attrgetter("group"), operator.attrgetter("dtype", "ndim")


class _At:
    """A node's "file:line" for messages, made only when a message is formatted (reading
    a node's line costs a search in its file's line index)."""
    __slots__ = ("node",)

    def __init__(self, node):
        self.node = node

    def __format__(self, spec):
        return f"{self.node.filename}:{self.node.line}"

    __str__ = __repr__ = lambda self: format(self)


class _Batch:
    """Face sets triangulated together: shapes ``batch`` ((chunk, node, state) each), their
    positions ``world`` (n_co per shape from co_off), triangles ``tris`` (indices into
    world) with the corner ``tri_c`` (into the joined coordIndex, shape s from ci_start[s])
    and face (numbered over the batch, shape s from face_base[s]) of each; the triangles of
    shape s are bounds[s]:bounds[s + 1]."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


class _Groups:
    """The states of a batch of shapes by their walk group (_State.group): ``states``, one
    state of each group (those of a group differ in material and coords only, so values
    but those two are read once per group), and ``of``, each shape's group in it."""

    def __init__(self, states, of=None):
        if of is None:
            numbers = np.fromiter(map(_GROUP, states), np.int64, len(states))
            _, first, of = np.unique(numbers, return_index=True, return_inverse=True)
            states = [states[i] for i in first.tolist()]
        self.states, self.of = states, of.reshape(-1)

    def spread(self, values, dtype):
        """(shapes,) ``dtype`` array of ``values`` given per group."""
        return np.asarray(values, dtype)[self.of]

    def subset(self, keep):
        """The groups of the shapes ``keep`` (a bool mask) selects."""
        return _Groups(self.states, self.of[keep])


def _joined(arrays, dtype, count):
    """np.concatenate of ``arrays`` flattened, for arrays all of ``dtype`` holding ``count``
    values in all: their bytes joined (several times faster than np.concatenate for
    thousands of small arrays), or np.concatenate where one is not C-contiguous.  The
    result is writable."""
    try:
        out = np.frombuffer(bytearray().join(arrays), dtype)
    except TypeError:                           # not C-contiguous
        out = None
    if out is None or len(out) != count:
        out = np.concatenate([np.asarray(a, dtype).reshape(-1) for a in arrays]
                             + [np.zeros(0, dtype)])
    return out


def _primitive_key(node):
    """(kind, sizes, parts) of a Cube, Sphere, Cone or Cylinder node, or None when a size is
    not positive and finite (it then draws nothing)."""
    f, k = node.fields, node.kind
    sizes = {"Cube": ("width", "height", "depth"), "Sphere": ("radius",),
             "Cone": ("bottomRadius", "height"), "Cylinder": ("radius", "height")}[k]
    default = {"radius": 1.0, "bottomRadius": 1.0}
    dims = [f.get(name, default.get(name, 2.0)) for name in sizes]
    if not all(np.ndim(d) == 0 and np.isfinite(d) and 0 < d <= math3d.MAX_COORDINATE
               for d in dims):
        return None
    parts = tuple(sorted(f.get("parts", {"ALL"}))) if k in ("Cone", "Cylinder") else ()
    return k, tuple(float(d) for d in dims), parts


class _Mesh(NamedTuple):
    """A tessellated primitive (scene/primitives.py), in its own space."""
    key: tuple                     # (kind, sizes, parts)
    positions: np.ndarray          # (P, 3)
    normals: np.ndarray            # (P, 3)
    uv: np.ndarray                 # (P, 2)
    tris: np.ndarray               # (T, 3) CCW from outside
    part: np.ndarray               # (T,) part of each triangle (per-part materials)


class _PrimitiveUse(NamedTuple):
    """One primitive shape met by the walk, with what it shares with others looked up."""
    chunk: int
    node: object
    state: object
    mesh: _Mesh
    tri_material: np.ndarray       # (T,) scene material ids
    normal_matrix: np.ndarray      # (3, 3)


class _Block:
    """Triangles of one or more shapes (chunks) before vertices are shared.  Positions of
    different chunks never coincide in index; faces are numbered per block, increasing
    within each chunk.  ``normals``: (T, 3, 3) given corner normals or None (generated);
    ``given``: which triangles' rows of ``normals`` are given, where only some are (else
    None: all of them when there are normals)."""
    __slots__ = ("positions", "pos_chunk", "tris", "tri_chunk", "faces", "normals", "given",
                 "uv", "corner_material", "tri_material", "tri_texture", "tri_mask",
                 "tri_cull", "tri_crease")

    def __init__(self, **kw):
        for k in self.__slots__:
            setattr(self, k, kw.get(k))

    def given_mask(self):
        """(T,) bool: whether each triangle's normals are given."""
        if self.given is not None:
            return self.given
        return np.full(len(self.tris), self.normals is not None)


def _texture_matrix(f):
    """Texture2Transform: scale and rotate about center, then translate (3x3, on (s, t, 1))."""
    def t2(v):
        m = np.eye(3)
        m[:2, 2] = v
        return m
    c = np.asarray(f.get("center", (0, 0)), float)
    a = float(f.get("rotation", 0.0))
    r = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    sc = np.diag([*np.asarray(f.get("scaleFactor", (1, 1)), float), 1.0])
    return t2(f.get("translation", (0, 0))) @ t2(c) @ r @ sc @ t2(-c)


def transform_matrix(node):
    f, t = node.fields, node.kind
    if t == "Translation":
        return math3d.translate(f.get("translation", (0, 0, 0)))
    if t == "Rotation":
        r = f.get("rotation", (0, 0, 1, 0))
        return math3d.rotate_axis_angle(r[:3], r[3])
    if t == "Scale":
        return math3d.scale(f.get("scaleFactor", (1, 1, 1)))
    if t == "MatrixTransform":
        m = np.asarray(f.get("matrix", np.eye(4).reshape(-1)), float).reshape(4, 4)
        return m.T                              # row-major with translation in the last row
    # Transform = T C R SR S SR^-1 C^-1
    tr = math3d.translate(f.get("translation", (0, 0, 0)))
    c = np.asarray(f.get("center", (0, 0, 0)), float)
    r = f.get("rotation", (0, 0, 1, 0))
    so = f.get("scaleOrientation", (0, 0, 1, 0))
    sr = math3d.rotate_axis_angle(so[:3], so[3])
    return (tr @ math3d.translate(c) @ math3d.rotate_axis_angle(r[:3], r[3]) @ sr
            @ math3d.scale(f.get("scaleFactor", (1, 1, 1))) @ sr.T @ math3d.translate(-c))


def _finite(*values):
    """True when every number in ``values`` (scalars or arrays) is finite."""
    return all(np.isfinite(np.asarray(v, np.float64)).all() for v in values)


def _coords_ok(world):
    """(P,) bool: the positions the device can hold (finite, within MAX_COORDINATE)."""
    ok = np.abs(world) <= math3d.MAX_COORDINATE
    return ok[:, 0] & ok[:, 1] & ok[:, 2]


class Builder:
    def __init__(self, log, load_inline, limits=DEFAULT_LIMITS):
        self.log = log
        self.limits = limits                  # clraster.limits.LoadLimits
        self.load_inline = load_inline        # path -> root Node (raises ClrasterError)
        self.records = []                     # (node, state snapshot) of every shape, in order
        self.line_records = []                # the same of every IndexedLineSet and PointSet
        self.materials = []
        self._material_ids = {}
        self._material_of = {}                # (id(Material node), index) -> scene material
        self.lights, self.cameras = [], []
        self.textures = []
        self._texture_ids = {}
        self._texture_pixels = 0              # decoded pixels of the textures so far
        self._inlines = {}                    # id(WWWInline node) -> (root, path)
        self._own_triangles = {}              # id(shape node) -> upper bound of its triangles
        self._triangles = 0                   # upper bound of the triangles recorded so far
        self._det_negative = {}               # id(matrix) -> mirrors (det < 0)
        self._linear_mirrors = {}             # 3x3 bytes -> the same
        self._masks = {}                      # lights tuple -> bit mask
        self._meshes = {}                     # (kind, sizes, parts) -> tessellated primitive
        self._primitive_keys = {}             # id(primitive node) -> (kind, sizes, parts)
        self._primitive_materials = {}        # (material node, binding, kind...) -> ids
        self._material_patterns = {}          # id(those ids) -> which triangles share one
                                              # (their count where all do)
        self._normal_matrices = {}            # matrix bytes -> 3x3 normal matrix
        self._references = {}                 # (file, name) -> resolved path or FileRefused
        self._shares_nodes = True             # False: the parser found no USE nor inline
        self._text_layouts = {}               # (id(AsciiText), id(FontStyle)) -> TextMesh
        self._text_of_chunk = {}              # record number -> TextMesh of an AsciiText
        self._text_characters = 0             # AsciiText characters laid out so far
        self._text_missing = None             # why text cannot be drawn ("": it can)
        self.lods = []                        # scene.lod.Lod per LOD with a range met
        self._n_branches = 0                  # LOD branches numbered so far

    # -- budgets -------------------------------------------------------------------------
    def _children(self, node, active=None):
        """The nodes the traversal enters below ``node`` (one inline root for a WWWInline)."""
        k = node.is_a or node.type
        if k in _GROUPS:
            return node.children
        if k == "Switch":
            which = node.fields.get("whichChild", -1)
            which = int(which) if _finite(which) else -1
            if which == -3:
                return node.children
            return [node.children[which]] if 0 <= which < len(node.children) else []
        if k == "LOD":
            return node.children[:_lod_levels_built(node)]
        if k == "WWWInline":
            root, path = self.inline(node)
            if root is None or (active is not None and path in active):
                return []
            return [root]
        return []

    def _own_bound(self, node):
        """Upper bound of the triangles ``node`` itself adds (0 but for shapes)."""
        k = node.is_a or node.type
        if k == "IndexedFaceSet":
            # a face of c corners gives at most c - 2 triangles
            ci = np.asarray(node.fields.get("coordIndex", _DEFAULT_COORD_INDEX))
            if len(ci) >= _EXACT_BOUND_CORNERS:
                lengths = np.diff(np.r_[-1, np.flatnonzero(ci < 0), len(ci)]) - 1
                bound = int(np.maximum(lengths - 2, 0).sum())
            elif len(ci) >= 3:
                # small: corners - 2 per face (a face of one corner lowers this by one; the
                # scene's final count is exact, and max_nodes bounds repeats of small shapes)
                seps = int(np.count_nonzero(ci < 0))
                bound = max(len(ci) - 3 * seps - (2 if ci[-1] >= 0 else 0), 0)
            else:
                bound = 0
        elif k in _PRIMITIVES:
            bound = max_triangles(k)
        elif k == "IndexedLineSet":         # segments (a PointSet's count needs its state)
            bound = line_point_bound(node, None)
        else:
            return 0
        self._own_triangles[id(node)] = bound
        return bound

    def _shapes_bound(self, shapes):
        """The sum of :meth:`_own_bound` over the shape nodes ``shapes`` (every shape of a
        tree, in the order the walk meets them), each shape's bound kept for the traversal;
        the small face sets (most shapes of a node-heavy file) are bounded together by
        numpy.  When all are small face sets, the walk gets the bounds' running sums and
        the batch the coordIndex lists (``_shape_prefix``, ``_face_set_lists``)."""
        # the small face sets: all of them as (nodes, coordIndex arrays, lengths), or the
        # (node, coordIndex) pairs of some
        small, pairs, total, lists = None, [], 0, None
        cis = None
        if set(map(_TYPE, shapes)) == {"IndexedFaceSet"}:      # read by C-level maps
            cis = list(map(dict.get, map(_FIELDS, shapes), itertools.repeat("coordIndex")))
            if set(map(type, cis)) != {np.ndarray} or \
                    set(map(_DTYPE_NDIM, cis)) != {(_INT64, 1)}:
                cis = None
        if cis is not None:
            lengths = np.fromiter(map(len, cis), np.int64, len(cis))
            is_small = (lengths >= 3) & (lengths < _EXACT_BOUND_CORNERS)
            if is_small.all():
                small = lists = (shapes, cis, lengths)
            else:
                keep = is_small.tolist()
                pairs = [(n, ci) for n, ci, x in zip(shapes, cis, keep) if x]
                total += sum(self._own_bound(n) for n, x in zip(shapes, keep) if not x)
        else:
            for node in shapes:
                ci = node.fields.get("coordIndex") if node.type == "IndexedFaceSet" else None
                if (isinstance(ci, np.ndarray) and ci.dtype == np.int64 and ci.ndim == 1
                        and 3 <= len(ci) < _EXACT_BOUND_CORNERS):
                    pairs.append((node, ci))
                else:
                    total += self._own_bound(node)
        if pairs:
            nodes, small_cis = zip(*pairs)
            small = (nodes, small_cis, np.fromiter(map(len, small_cis), np.int64, len(pairs)))
        if small is not None:
            # the small-face-set bound of _own_bound for each list at once
            nodes, small_cis, lengths = small
            joined = _joined(small_cis, _INT64, int(lengths.sum()))
            ends = np.cumsum(lengths)
            seps = np.add.reduceat((joined < 0).astype(np.int64), ends - lengths)
            open_end = joined[ends - 1] >= 0
            bounds = np.maximum(lengths - 3 * seps - 2 * open_end, 0)
            if lists is not None:               # every shape: running sums, no dict
                self._face_set_lists = lists + (joined,)
                self._shape_prefix = np.r_[0, np.cumsum(bounds)].tolist()
            else:
                self._own_triangles.update(zip(map(id, nodes), bounds.tolist()))
            total += int(bounds.sum())
        return total

    def _check_budgets(self, root, root_path):
        """Bound the expanded tree's triangles and nodes by one memoised pass over the
        distinct nodes (iterative: deep files are fine), and raise BudgetError past a
        budget, before anything is built.  A tree the parser found to be its own expansion
        (its ``census``: no USE, inline, Switch or LOD) is bounded from that count and its
        list of shapes instead."""
        census = getattr(root, "census", None)
        if census is not None:
            n_nodes, shapes = census
            self._budget("max_triangles", self._shapes_bound(shapes), "triangles")
            self._budget("max_nodes", n_nodes, "nodes")
            return
        memo = {}                                  # id(node) -> (triangles, nodes)
        active = [root_path]                       # inline files being read, for cycles
        on_stack = set()
        own_bound = self._own_bound
        stack = [(root, None, False)]              # (node, its children once entered, file)
        while stack:
            node, kids, pushed = stack.pop()
            key = id(node)
            if kids is not None:                   # leaving: its children are done
                tris, nodes = own_bound(node), 1
                for c in kids:
                    sub = memo.get(id(c))
                    if sub is not None:
                        tris += sub[0]
                        nodes += sub[1]
                memo[key] = (tris, nodes)
                on_stack.discard(key)
                if pushed:
                    active.pop()
                continue
            if key in memo or key in on_stack:
                continue
            on_stack.add(key)
            kids = self._children(node, active)
            pushed = (node.is_a or node.type) == "WWWInline" and bool(kids)
            if pushed:
                active.append(self._inlines[key][1])
            stack.append((node, kids, pushed))
            for c in reversed(kids):
                ck = id(c)
                if ck in memo or ck in on_stack:
                    continue
                if not c.children and (c.is_a or c.type) != "WWWInline":
                    memo[ck] = (own_bound(c), 1)      # a leaf: no need to enter it
                else:
                    stack.append((c, None, False))
        tris, nodes = memo[id(root)]
        self._budget("max_triangles", tris, "triangles")
        self._budget("max_nodes", nodes, "nodes")

    def _budget(self, name, needed, what):
        limit = getattr(self.limits, name)
        if needed > limit:
            how = ("--max-triangles N on the command line, max_triangles=N in clraster.load"
                   if name == "max_triangles" else
                   "limits=clraster.LoadLimits(max_nodes=N) in clraster.load")
            raise BudgetError(f"the scene expands to up to {needed} {what} (DEF/USE and "
                              f"inlines repeated), over the budget of {limit} ({name}); "
                              f"raise it with {how}")

    # -- state nodes ---------------------------------------------------------------------
    def _checked(self, node, name, value, default, lo=None, hi=None):
        """``value`` of field ``name`` as float64 array: not finite -> ``default``, outside
        [lo, hi] -> clamped, each with a warning naming file and line."""
        arr = np.asarray(value, np.float64)
        if not np.isfinite(arr).all():
            self.log.warn(("value", node.kind, name), f"{node.filename}:{node.line}: "
                          f"{node.kind}.{name} is not finite; the default is used")
            return np.asarray(default, np.float64)
        if (lo is not None and (arr < lo).any()) or (hi is not None and (arr > hi).any()):
            self.log.warn(("range", node.kind, name), f"{node.filename}:{node.line}: "
                          f"{node.kind}.{name} outside "
                          + (f"[{lo}, {hi}]" if hi is not None else f"[{lo}, ...]")
                          + "; clamped")
            arr = np.clip(arr, lo, np.inf if hi is None else hi)
        return arr

    def material_id(self, node, i):
        f = node.fields if node is not None else {}
        get = f.get
        amb, dif, spe = get("ambientColor"), get("diffuseColor"), get("specularColor")
        if (amb is not None and dif is not None and spe is not None
                and len(amb) == 0 and len(dif) == 0 and len(spe) == 0):
            amb = dif = spe = _ZERO_RGB               # "pre-lit": emissive colour only
        else:
            amb = self._color(node, "ambientColor", amb, i, (0.2, 0.2, 0.2))
            dif = self._color(node, "diffuseColor", dif, i, (0.8, 0.8, 0.8))
            spe = self._color(node, "specularColor", spe, i, _ZERO_RGB)
        key = (amb, dif, spe, self._color(node, "emissiveColor", get("emissiveColor"), i,
                                          _ZERO_RGB),
               # shininess past [0, 1] is clamped where it is used (Material.exponent); here
               # only to what the device's float32 holds
               self._factor(node, "shininess", get("shininess"), i, 0.2, math3d.MAX_COORDINATE),
               self._factor(node, "transparency", get("transparency"), i, 0.0, 1.0))
        mid = self._material_ids.get(key)     # (a key's hash is worked out each time)
        if mid is None:
            mid = self._material_ids[key] = len(self.materials)
            self.materials.append(Material(ambient=key[0], diffuse=key[1], specular=key[2],
                                           emissive=key[3], shininess=key[4],
                                           transparency=key[5]))
        return mid

    def _color(self, node, name, v, i, default):
        """Entry ``i`` of colour field ``name`` (value ``v``) as floats in [0, 1]."""
        if v is None or len(v) == 0:
            return default
        v = v[min(int(i), len(v) - 1)]
        v = tuple(v.tolist() if isinstance(v, np.ndarray) else map(float, v))
        r, g, b = v
        if not (0.0 <= r <= 1.0 and 0.0 <= g <= 1.0 and 0.0 <= b <= 1.0):   # NaN too
            v = tuple(map(float, self._checked(node, name, v, default, 0.0, 1.0)))
        return v

    def _factor(self, node, name, v, i, default, hi):
        """Entry ``i`` of float field ``name`` (value ``v``), at least 0 (and at most hi)."""
        v = default if v is None or len(v) == 0 else float(v[min(int(i), len(v) - 1)])
        if not (0.0 <= v <= (np.inf if hi is None else hi)):
            v = float(self._checked(node, name, v, default, 0.0, hi))
        return v

    def _material(self, node, i):
        """Scene material of entry ``i`` of a Material node, made once per (node, entry)."""
        key = (id(node), i)
        mid = self._material_of.get(key)
        if mid is None:
            mid = self._material_of[key] = self.material_id(node, i)
        return mid

    def _first_materials(self, nodes, entries=None):
        """[self._material(node, 0) for node in nodes] (Material nodes, None for the
        defaults; or entry ``entries[k]`` of node k), numbered in the same order, with the
        values of the (node, entry) pairs not seen yet read and checked as one (nodes, 14)
        block.  Nodes whose values would need a warning (not finite, out of range) or are
        not the parser's arrays are all made one by one, so their warnings and numbers are
        those of :meth:`material_id`."""
        material_of = self._material_of
        keys = list(zip(map(id, nodes), itertools.repeat(0) if entries is None else entries))
        node_of = dict(zip(keys, nodes))            # the distinct pairs, in order
        if not material_of.keys().isdisjoint(node_of):
            node_of = {k: v for k, v in node_of.items() if k not in material_of}
        if node_of:
            rows = self._material_rows(list(node_of.values()),
                                       None if entries is None else [k[1] for k in node_of])
            if rows is None:
                return [self._material(node, e) for node, (_, e) in zip(nodes, keys)]
            # the keys of material_id, tuples of Python floats, made by zip
            c = rows.T.tolist()
            values = list(zip(zip(c[0], c[1], c[2]), zip(c[3], c[4], c[5]),
                              zip(c[6], c[7], c[8]), zip(c[9], c[10], c[11]), c[12], c[13]))
            material_ids, materials = self._material_ids, self.materials
            ids = range(len(materials), len(materials) + len(values))
            fresh = dict(zip(values, ids))      # (update reuses the hashes worked out here)
            if len(fresh) == len(values) and (not material_ids
                                              or material_ids.keys().isdisjoint(fresh)):
                # all new and distinct (one Material node per shape, as exporters write)
                material_ids.update(fresh)
                materials.extend(itertools.starmap(Material, values))
            else:
                ids = []
                for value in values:
                    mid = material_ids.get(value)
                    if mid is None:
                        mid = material_ids[value] = len(materials)
                        materials.append(Material(*value))
                    ids.append(mid)
            material_of.update(zip(node_of, ids))
            if len(node_of) == len(keys):           # every node new and met once
                return list(ids)
        return list(map(material_of.__getitem__, keys))

    @staticmethod
    def _material_rows(nodes, entries=None):
        """(nodes, 14) float64: entry 0 (or ``entries``, one per node) of each Material
        node's ambient, diffuse, specular and emissive colours, shininess and transparency
        (the defaults where a field is absent or empty; a field's last value for an entry
        past its end; a "pre-lit" node's first three colours 0), as :meth:`material_id`
        reads them; None when a value is not a parser's array of its field or lies outside
        what material_id takes without a warning.  A field that every node gives as one
        entry (or not at all) is read by its bytes; the fields no node gives are skipped."""
        fields = list(map(_FIELDS, nodes)) if None not in nodes else \
            [node.fields if node is not None else {} for node in nodes]
        n = len(fields)
        rows = np.tile(_MATERIAL_DEFAULTS, (n, 1))
        named = set().union(*fields)
        empty = []
        for (name, width), col in zip(_MATERIAL_FIELDS, _MATERIAL_COLUMNS):
            is_empty = np.zeros(n, bool)
            empty.append(is_empty)
            if name not in named:
                continue
            # one entry per node, or the default's: the field's column by its bytes
            default = _MATERIAL_ENTRIES[name]
            values = list(map(dict.get, fields, itertools.repeat(name, n),
                              itertools.repeat(default, n)))
            try:                        # (one entry: one row of the field's width)
                one_entry = (set(map(len, values)) == {1}
                             and set(map(_DTYPE, values)) == {_FLOAT64}
                             and set(map(_NBYTES, values)) == {default.nbytes})
            except (AttributeError, TypeError):     # a value that is not an array
                one_entry = False
            if one_entry:
                rows[:, col:col + width] = _joined(values, _FLOAT64, n * width).reshape(n, width)
                continue
            values = [v if v is not default else None for v in values]
            ids = list(map(id, values))         # (counted by id: arrays do not compare)
            missing = ids.count(id(None))
            given = np.arange(n) if not missing else \
                np.flatnonzero(np.array(ids) != id(None))
            arrays = values if not missing else [values[i] for i in given.tolist()]
            shape = (0,) if width == 1 else (0, width)
            try:                        # (a value that is not an array of floats raises)
                lengths = np.fromiter(map(len, arrays), np.intp, len(arrays))
                if (lengths == 1).all():
                    filled, firsts = given, arrays
                elif entries is None:
                    keep = np.flatnonzero(lengths)
                    filled, firsts = given[keep], [arrays[i][:1] for i in keep.tolist()]
                else:
                    keep = np.flatnonzero(lengths)
                    at = np.minimum(np.asarray(entries)[given[keep]], lengths[keep] - 1)
                    filled = given[keep]
                    firsts = [arrays[i][a:a + 1] for i, a in zip(keep.tolist(), at.tolist())]
                block = np.concatenate(firsts + [np.zeros(shape)], casting="no")
            except (TypeError, ValueError):
                return None
            if block.dtype != np.float64 or block.shape != (len(filled),) + shape[1:]:
                return None
            rows[filled, col:col + width] = block.reshape(len(filled), width)
            is_empty[given[lengths == 0]] = True
        # "pre-lit": ambient, diffuse and specular all given empty -> emissive colour only
        rows[empty[0] & empty[1] & empty[2], :9] = 0.0
        colours, shininess, transparency = rows[:, :12], rows[:, 12], rows[:, 13]
        if not ((colours >= 0.0) & (colours <= 1.0)).all() or \
                not ((shininess >= 0.0) & (shininess <= math3d.MAX_COORDINATE)).all() or \
                not ((transparency >= 0.0) & (transparency <= 1.0)).all():
            return None
        return rows

    def material_count(self, node):
        if node is None:
            return 1
        return max([1] + [len(v) for k, v in node.fields.items() if k != "isA"
                          and hasattr(v, "__len__")])

    def texture(self, node):
        f = node.fields
        where = _At(node)
        filename = f.get("filename", "")
        image = f.get("image")
        wrap = (f.get("wrapS", "REPEAT"), f.get("wrapT", "REPEAT"))
        if filename:
            try:
                path = self._resolved(node, filename)
            except FileRefused as exc:
                self.log.warn("texture-url" if is_url(filename) else ("texture", filename),
                              f"{where}: texture {exc}")
            else:
                key = (str(path), wrap)
                if key in self._texture_ids:
                    return self._texture_ids[key]
                limits = self._texture_limits()
                try:
                    rgba, comps = load_image(path, limits)
                except TextureLoadError as exc:
                    if limits is not self.limits:     # held to what is left of the total
                        exc = (f"{exc}: the scene's textures already hold "
                               f"{self._texture_pixels} pixels of LoadLimits."
                               f"max_total_texture_pixels = "
                               f"{self.limits.max_total_texture_pixels}")
                    self.log.warn(("texture", str(path)), f"{where}: {exc}; "
                                  + ("using the inline image" if image and image[0] else
                                     "drawn untextured"))
                else:
                    return self._add_texture(key, Texture(rgba, wrap[0], wrap[1], comps,
                                                          path.name))
        if image is not None and image[0] > 0 and image[1] > 0 and image[2] > 0:
            w, h, nc, vals = image
            return self._add_texture(None, Texture(sfimage_to_rgba(w, h, nc, vals), wrap[0],
                                                   wrap[1], nc, "inline"))
        return -1

    def _texture_limits(self):
        """The limits one more texture file is read under: its decoded size is held to
        what is left of max_total_texture_pixels."""
        left = self.limits.max_total_texture_pixels - self._texture_pixels
        if left >= self.limits.max_texture_pixels:
            return self.limits
        return replace(self.limits, max_texture_pixels=max(1, left))

    def _add_texture(self, key, tex):
        self._texture_pixels += tex.image.shape[0] * tex.image.shape[1]
        self.textures.append(tex)
        if key is not None:
            self._texture_ids[key] = len(self.textures) - 1
        return len(self.textures) - 1

    def _drop(self, node, what):
        self.log.warn(("dropped", node.kind), f"{node.filename}:{node.line}: {node.kind} "
                      f"dropped: {what}")

    def camera(self, node, st):
        f = node.fields
        ori = f.get("orientation", np.array([0, 0, 1, 0.0]))
        position = f.get("position", (0, 0, 1))
        focal = f.get("focalDistance", 5.0)
        if not _finite(ori, position, focal, st.matrix):
            return self._drop(node, "a value that is not finite (the default camera is used)")
        pos = math3d.transform_points(st.matrix, [position])[0]
        rot = st.matrix[:3, :3] @ math3d.rotate_axis_angle(ori[:3], ori[3])[:3, :3]
        if not (_finite(pos, rot) and (np.abs(pos) <= math3d.MAX_COORDINATE).all()):
            return self._drop(node, "its position is not finite after the transforms above it")
        u, _, vt = np.linalg.svd(rot)          # drop any scale of the current transform
        r = u @ vt
        if np.linalg.det(r) < 0:
            r = u @ np.diag([1, 1, -1]) @ vt
        if float(focal) <= 0:
            self.log.warn(("range", node.kind, "focalDistance"), f"{node.filename}:"
                          f"{node.line}: {node.kind}.focalDistance {float(focal)} is not "
                          "positive; 5 is used")
            focal = 5.0
        common = dict(position=tuple(pos), orientation=axis_angle_from_matrix(r),
                      focal_distance=float(focal))
        if node.kind == "PerspectiveCamera":
            angle = float(f.get("heightAngle", 0.785398))
            if not (0 < angle < np.pi):
                return self._drop(node, f"heightAngle {angle} is not between 0 and pi "
                                  "(the default camera is used)")
            cam = PerspectiveCamera(height_angle=angle, **common)
        else:
            height = float(f.get("height", 2.0))
            if not (0 < height <= math3d.MAX_COORDINATE):
                return self._drop(node, f"height {height} is not positive "
                                  "(the default camera is used)")
            cam = OrthographicCamera(height=height, **common)
        self.cameras.append(cam)

    def light(self, node, st):
        if len(self.lights) >= self.limits.max_lights:
            self.log.warn("light-budget", f"{_At(node)}: more than {self.limits.max_lights} "
                          "lights; this one and later ones dropped (LoadLimits.max_lights)")
            return
        f = node.fields
        color = f.get("color", (1.0, 1.0, 1.0))
        intensity = f.get("intensity", 1.0)
        if not _finite(color, intensity, st.matrix):
            return self._drop(node, "a value that is not finite")
        common = dict(color=tuple(map(float, self._checked(node, "color", color, (1, 1, 1),
                                                            0.0, 1.0))),
                      intensity=float(self._checked(node, "intensity", intensity, 1.0, 0.0,
                                                    1.0)),
                      on=bool(f.get("on", True)))
        rot = st.matrix[:3, :3]
        if node.kind in ("DirectionalLight", "SpotLight"):
            d = rot @ np.asarray(f.get("direction", (0, 0, -1.0)), float)
            if not _coords_ok(d[None])[0] or not d.any():
                return self._drop(node, "its direction is zero or not finite (after the "
                                  "transforms above it)")
        if node.kind == "DirectionalLight":
            li = DirectionalLight(direction=tuple(d), **common)
        else:
            loc = math3d.transform_points(st.matrix, [f.get("location", (0, 0, 1.0))])[0]
            if not _coords_ok(loc[None])[0]:
                return self._drop(node, "its location is not finite (after the transforms "
                                  "above it)")
            loc = tuple(loc)
            if node.kind == "PointLight":
                li = PointLight(location=loc, **common)
            else:
                drop = f.get("dropOffRate", 0.0)
                cut = f.get("cutOffAngle", 0.785398)
                if not _finite(drop, cut):
                    return self._drop(node, "a value that is not finite")
                li = SpotLight(location=loc, direction=tuple(d),
                               drop_off_rate=float(self._checked(node, "dropOffRate", drop,
                                                                 0.0, 0.0, 1.0)),
                               cut_off_angle=float(self._checked(node, "cutOffAngle", cut,
                                                                 0.785398, 0.0, np.pi)),
                               **common)
        self.lights.append(li)
        st.lights = st.lights + (len(self.lights) - 1,)

    # -- traversal -----------------------------------------------------------------------
    def traverse(self, root):
        with np.errstate(all="ignore"), collector.paused():
            try:
                root_path = str(Path(root.filename).resolve())
            except (OSError, RuntimeError, ValueError):
                root_path = root.filename
            self._shares_nodes = getattr(root, "census", None) is None
            # (census shapes, their coordIndex arrays, lengths, joined): every shape of a
            # tree of small face sets, as the budget pass read them for the batch to reuse
            self._face_set_lists = None
            # the bounds of the shapes before each shape, in the walk's order, where the
            # budget pass has them (a tree of small face sets that is its own expansion)
            self._shape_prefix = None
            self._check_budgets(root, root_path)
            self._walk(root, root_path)

    def _walk(self, root, root_path):
        st = _State(np.eye(4), np.zeros((1, 3)), tex_matrix=np.eye(3))
        # the groups being visited, innermost last: (iterator over the nodes left to visit,
        # the state restored once they are done (a Separator's) or None, and the
        # (operation, argument) steps run then: "restore" a saved state, "restore_matrix",
        # "end_inline" and an LOD's steps).  A group's nodes are visited by the inner
        # ``for``, without a round trip through a stack per node; entering a group pushes
        # its frame and goes on there.
        frames = [(iter((root,)), None, ())]
        push = frames.append
        active_inlines = [root_path]           # the files being read, outermost first
        max_nodes, max_tris = self.limits.max_nodes, self.limits.max_triangles
        own_triangles, own_bound = self._own_triangles, self._own_bound
        records, text_records = self.records, self._text_of_chunk
        record = records.append
        # a tree's shapes bounded by the budget pass (within max_triangles together): the
        # walk counts the other triangles (lines, points, text) and adds the shapes' met so
        # far where it checks or hands on the count
        prefix = self._shape_prefix
        record_line = self.line_records.append
        copy, state_node, groups = _State.copy, self._state_node, _STATE_GROUPS
        triangles = self._triangles            # (kept here, and in self while others add)
        visits = 0
        # copy on write: ``st`` may be shared (saved for a restore, or recorded with a
        # shape) unless ``owned``; it is copied before its first change then; any change
        # but of the material or coordinates gives it a new ``group``
        owned = True
        while frames:
            nodes, saved, steps = frames[-1]
            for node in nodes:
                visits += 1
                if visits > max_nodes:
                    self._budget("max_nodes", visits, "nodes")
                k = node.is_a or node.type
                # the kinds in the order of how often files hold them: a Separator,
                # Material, Coordinate3 and IndexedFaceSet per shape as exporters write them
                if k == "Separator" or k == "WWWAnchor":
                    push((iter(node.children), st, ()))
                    owned = False
                    break
                elif k == "Material":
                    if not owned:
                        st, owned = copy(st), True
                    st.material = node
                elif k == "Coordinate3":
                    if not owned:
                        st, owned = copy(st), True
                    st.coords = _points(node.fields.get("point"), 3, 1)
                elif k == "IndexedFaceSet" or k in _PRIMITIVES:
                    if prefix is None:
                        bound = own_triangles.get(id(node))
                        triangles += own_bound(node) if bound is None else bound
                        if triangles > max_tris:
                            self._budget("max_triangles", triangles, "triangles")
                    elif triangles:             # with the lines, points or text before
                        total = triangles + prefix[len(records) - len(text_records) + 1]
                        if total > max_tris:
                            self._budget("max_triangles", total, "triangles")
                    record((node, st))
                    owned = False
                elif k == "IndexedLineSet" or k == "PointSet":
                    triangles += line_point_bound(node, st)
                    total = triangles if prefix is None else \
                        triangles + prefix[len(records) - len(text_records)]
                    if total > max_tris:
                        self._budget("max_triangles", total, "triangles")
                    record_line((node, st))
                    owned = False
                elif k in _TRANSFORMS:
                    matrix = st.matrix @ transform_matrix(node)
                    if not owned:
                        st, owned = copy(st), True
                    st.matrix = matrix
                    st.identity = False
                    st.group = next(groups)
                elif k == "Group":
                    push((iter(node.children), None, ()))
                    break
                elif k == "TransformSeparator":
                    push((iter(node.children), None,
                          (("restore_matrix", (st.matrix, st.identity)),)))
                    break
                elif k == "LOD":
                    ops = self._lod_ops(node, st)
                    if ops is None:             # no range: the first level, as a Group
                        push((iter(node.children[:1]), None, ()))
                    else:
                        frames.extend(reversed(self._step_frames(ops)))
                        owned = False
                    break
                elif k == "Switch":
                    push((iter(self._children(node)), None, ()))
                    break
                elif k == "WWWInline":          # read as if it were a Separator here
                    inline_root, path = self.inline(node)
                    if inline_root is None:
                        continue
                    if path in active_inlines:
                        chain = " -> ".join(Path(p).name for p in active_inlines
                                            [active_inlines.index(path):] + [path])
                        self.log.warn(("inline-cycle", path), f"{node.filename}:{node.line}: "
                                      f"WWWInline {quote(node.fields.get('name', ''))} would "
                                      f"read {path} again ({chain}); cycle cut")
                        continue
                    active_inlines.append(path)
                    push((iter((inline_root,)), st, (("end_inline", path),)))
                    owned = False
                    break
                else:
                    if not owned:
                        st, owned = copy(st), True
                    shapes = 0 if prefix is None else prefix[len(records) - len(text_records)]
                    self._triangles = triangles + shapes    # (AsciiText adds its triangles)
                    state_node(k, node, st)
                    triangles = self._triangles - shapes
                    st.group = next(groups)
            else:                               # the group's nodes are done
                frames.pop()
                if saved is not None:
                    st, owned = saved, False
                for op, arg in steps:
                    if op == "restore":
                        st, owned = arg, False
                    elif op == "restore_matrix":
                        if not owned:
                            st, owned = copy(st), True
                        st.matrix, st.identity = arg
                        st.group = next(groups)
                    elif op == "lod_branch":    # entering a level of an LOD (_lod_ops)
                        if not owned:
                            st, owned = copy(st), True
                        st.branch = arg
                        st.group = next(groups)
                    elif op == "lod_hold":      # leaving the first level: its state goes on
                        arg[0], owned = st, False
                    elif op == "lod_release":   # after the last level: the held state
                        held, parent = arg
                        st, owned = copy(held[0]), True
                        st.branch = parent
                        st.group = next(groups)
                    else:                       # end_inline
                        active_inlines.pop()
        self._triangles = triangles + (0 if prefix is None else
                                       prefix[len(records) - len(text_records)])

    @staticmethod
    def _step_frames(steps):
        """Frames of :meth:`_walk` for a list of nodes and (operation, argument) steps (an
        LOD's, from :meth:`_lod_ops`), in the order they run: a frame per node, with the
        steps that follow it, after a frame without nodes for the steps before the first."""
        frames = [(iter(()), [])]
        for item in steps:
            if type(item) is tuple:
                frames[-1][1].append(item)
            else:
                frames.append((iter((item,)), []))
        return [(nodes, None, tuple(after)) for nodes, after in frames]

    def _lod_ops(self, node, st):
        """What the traversal runs for an LOD node with a range: every level built, each
        from the LOD's state and tagged with its own branch; the state the first level
        leaves goes on after the LOD (as when the first level alone is drawn).  None when
        the LOD has no range, or one that cannot be used (warned): its first level only."""
        if not node.children or "range" not in node.fields:
            return None
        ranges = _lod_ranges(node)
        center = np.asarray(node.fields.get("center", (0.0, 0.0, 0.0)), np.float64)
        world = math3d.transform_points(st.matrix, center.reshape(1, 3))[0] \
            if center.shape == (3,) else center
        if ranges is None or world.shape != (3,) or not _finite(world):
            self.log.warn(("lod-range", node.filename), f"{_At(node)}: LOD range or center "
                          "that is not finite, or ranges that decrease; its first level is "
                          "drawn from every distance")
            return None
        built = _lod_levels_built(node)
        if built < 2:                       # one level drawn from every distance
            return None
        branches = tuple(range(self._n_branches, self._n_branches + built))
        self._n_branches += built
        self.lods.append(Lod(tuple(float(v) for v in world), ranges, st.branch, branches))
        held = [None]
        ops = [("lod_branch", branches[0]), node.children[0], ("lod_hold", held)]
        for b, child in zip(branches[1:], node.children[1:built]):
            ops += [("restore", st), ("lod_branch", b), child]
        ops.append(("lod_release", (held, st.branch)))
        return ops

    def _state_node(self, k, node, st):
        """The traversal's visit of a node that is neither a shape, a group nor a transform:
        it changes ``st`` (bindings, normals, textures, hints, lights) or adds a camera."""
        f = node.fields
        if k == "MaterialBinding":
            st.material_binding = f.get("value", "OVERALL")
        elif k == "NormalBinding":
            st.normal_binding = f.get("value", "DEFAULT")
        elif k == "Normal":
            st.normals = _points(f.get("vector"), 3, 0)
        elif k == "TextureCoordinate2":
            st.tex_coords = _points(f.get("point"), 2, 1)
        elif k == "Texture2":
            st.texture = self.texture(node)
        elif k == "Texture2Transform":
            m = _texture_matrix(f)
            if _finite(m):
                st.tex_matrix = st.tex_matrix @ m
            else:
                self._drop(node, "a value that is not finite")
        elif k == "ShapeHints":
            st.vertex_ordering = f.get("vertexOrdering", "UNKNOWN_ORDERING")
            st.shape_type = f.get("shapeType", "UNKNOWN_SHAPE_TYPE")
            crease = f.get("creaseAngle", 0.5)
            if not (type(crease) is float and 0.0 <= crease <= np.pi):   # else: checked
                crease = float(self._checked(node, "creaseAngle", crease, 0.5, 0.0, np.pi))
            st.crease_angle = crease
        elif k in ("PerspectiveCamera", "OrthographicCamera"):
            self.camera(node, st)
        elif k in ("DirectionalLight", "PointLight", "SpotLight"):
            self.light(node, st)
        elif k == "FontStyle":
            st.font_style = node
        elif k == "AsciiText":
            self._ascii_text(node, st)

    # -- text ----------------------------------------------------------------------------
    def _ascii_text(self, node, st):
        """Lay out an AsciiText under the state's FontStyle (once per node and FontStyle;
        scene/text.py) and record it with a snapshot of the state: its triangles count in
        the triangle budget, its characters in max_text_characters."""
        if self._text_missing is None:
            self._text_missing = text.unavailable() or ""
        if self._text_missing:
            self.log.warn("text-extra", f"{_At(node)}: {self._text_missing}; not drawn")
            return
        left = self.limits.max_text_characters - self._text_characters
        past = (f"{_At(node)}: AsciiText past {self.limits.max_text_characters} characters "
                "in the scene (LoadLimits.max_text_characters); the rest is not drawn")
        if left <= 0:
            self.log.warn("text-budget", past)
            return
        key = (id(node), id(st.font_style))
        mesh = self._text_layouts.get(key)
        if mesh is None or mesh.characters > left:
            try:
                mesh = self._text_layout(node, st.font_style, left)
            except text.FontReadError as exc:
                self.log.warn(("text-font", str(exc)), f"{_At(node)}: AsciiText not drawn: "
                              f"{exc}")
                return
            if mesh.characters <= left:
                self._text_layouts[key] = mesh
        if mesh.characters > left:
            self.log.warn("text-budget", past)
        self._text_characters += min(mesh.characters, left)
        for kind, message in mesh.notes:
            self.log.warn((kind, node.filename), f"{_At(node)}: AsciiText: {message}")
        if len(mesh.triangles) == 0:
            return
        self._triangles += len(mesh.triangles)
        if self._triangles > self.limits.max_triangles:
            self._budget("max_triangles", self._triangles, "triangles")
        self._text_of_chunk[len(self.records)] = mesh
        self.records.append((node, st.copy()))

    def _text_layout(self, node, font_node, max_characters):
        """scene/text.py's layout of an AsciiText node under a FontStyle node (None: the
        defaults), its numbers checked first."""
        f = node.fields
        style = font_node.fields if font_node is not None else {}
        size = style.get("size", 10.0)
        if not (np.ndim(size) == 0 and np.isfinite(size)
                and 0 < size <= math3d.MAX_COORDINATE):
            self.log.warn(("range", "FontStyle", "size"), f"{_At(font_node)}: FontStyle.size "
                          "is not positive and finite; 10 is used")
            size = 10.0
        spacing = float(self._checked(node, "spacing", f.get("spacing", 1.0), 1.0,
                                      -math3d.MAX_COORDINATE, math3d.MAX_COORDINATE))
        widths = self._checked(node, "width", f.get("width", ()), (), 0.0,
                               math3d.MAX_COORDINATE).reshape(-1)
        family = self._text_enum(font_node, "family", style.get("family", "SERIF"),
                                 ("SERIF", "SANS", "TYPEWRITER"), "SERIF")
        flags = style.get("style", ())
        for flag in sorted(set(flags) - {"NONE", "BOLD", "ITALIC"}):
            self._text_enum(font_node, "style", flag, (), "NONE")
        justification = self._text_enum(node, "justification", f.get("justification", "LEFT"),
                                        ("LEFT", "CENTER", "RIGHT"), "LEFT")
        strings = f.get("string", [""])
        return text.layout([str(s) for s in strings], family, flags, float(size), spacing,
                           justification, widths.tolist(), max_characters)

    def _text_enum(self, node, name, value, choices, default):
        """``value`` of an enum field of FontStyle or AsciiText when it is one of
        ``choices``, else ``default`` with a warning."""
        if value in choices:
            return value
        self.log.warn(("enum", node.kind, name), f"{_At(node)}: {node.kind}.{name} "
                      f"{quote(str(value))} is not known; {default} is used")
        return default

    def _text_part(self, chunk, node, st):
        """Finished arrays (as :meth:`_finish` gives) of a recorded AsciiText: its laid-out
        glyphs moved by the state's transform, facing +Z of its space, in the state's
        material (one per line under PER_PART bindings), never culled; None when nothing
        is left.  A glyph's vertices are already shared and all of a vertex's corners
        agree in normal, material and texture coordinate, so no sharing pass is needed."""
        mesh, where = self._text_of_chunk[chunk], _At(node)
        world = math3d.transform_points(st.matrix, mesh.positions)
        tris = mesh.triangles
        ok = _coords_ok(world)
        if not ok.all():
            tri_ok = ok[tris].all(axis=1)
            self._warn_coords(where, int((~tri_ok).sum()))
            tris = tris[tri_ok]
            world = np.where(ok[:, None], world, 0.0)
        if len(tris) == 0:
            return None
        if self._mirrors(st):
            tris = tris[:, [0, 2, 1]]
        normal = math3d.transform_normals(st.matrix, [[0.0, 0.0, 1.0]])
        if not (np.isfinite(normal).all() and normal.any()):
            normal = np.array([[0.0, 0.0, 1.0]])       # a transform that flattens the text
        line = mesh.vertex_line
        if st.material_binding in ("PER_PART", "PER_PART_INDEXED"):
            parts = np.minimum(line, self.material_count(st.material) - 1)
        else:
            parts = np.zeros_like(line)
        ids = np.array([self._material(st.material, int(m)) for m in range(int(parts.max()) + 1)],
                       np.int64)
        vertex_material = ids[parts]
        t, n_v = len(tris), len(world)
        return dict(positions=world, normals=np.repeat(normal, n_v, axis=0),
                    vertex_material=vertex_material,
                    uv=self._uv_transform(st, mesh.uv, where) if st.texture >= 0 else None,
                    triangles=tris, v_chunk=np.full(n_v, chunk), tri_chunk=np.full(t, chunk),
                    tri_material=vertex_material[tris[:, 0]],
                    tri_texture=np.full(t, st.texture),
                    tri_mask=np.full(t, self._light_mask(st), np.uint64),
                    tri_cull=np.zeros(t, bool))

    def inline(self, node):
        """(root Node, resolved path) of a WWWInline's local file, or (None, None); each
        WWWInline node is resolved and read once (its warnings too)."""
        known = self._inlines.get(id(node))
        if known is None:
            known = self._inlines[id(node)] = self._read_inline(node)
        return known

    def _resolved(self, node, name):
        """resolve_reference of a texture or inline ``name`` that ``node``'s file names,
        once per (file, name): exporters name one image from thousands of Texture2 nodes.
        Raises FileRefused as resolve_reference does, each time."""
        key = (node.filename, name)
        found = self._references.get(key)
        if found is None:
            try:
                found = resolve_reference(node.filename, name, self.limits)
            except FileRefused as exc:
                found = exc
            self._references[key] = found
        if isinstance(found, FileRefused):
            raise FileRefused(*found.args)    # (a fresh one: no traceback piles up)
        return found

    def _read_inline(self, node):
        name = node.fields.get("name", "")
        where = _At(node)
        if not name:
            return None, None
        try:
            path = str(self._resolved(node, name))
        except FileRefused as exc:
            self.log.warn("inline-url" if is_url(name) else ("inline", name),
                          f"{where}: WWWInline {exc}")
            return None, None
        try:
            return self.load_inline(path), path
        except ClrasterError as exc:
            # a broken inline is a warning and the rest renders; so is one past a byte or
            # file-count budget (those budgets are about the inline's own reading)
            self.log.warn(("inline", path), f"{where}: WWWInline {quote(name)} skipped: {exc}")
            return None, None

    # -- shapes --------------------------------------------------------------------------
    def _light_mask(self, st):
        mask = self._masks.get(st.lights)
        if mask is None:
            mask = 0
            for i in st.lights:
                if i < MAX_SCOPED_LIGHTS:
                    mask |= 1 << i
            self._masks[st.lights] = mask
        return mask

    def _mirrors(self, st):
        """True when the state's transform mirrors (its 3x3 has a negative determinant)."""
        if st.identity:
            return False
        neg = self._det_negative.get(id(st.matrix))
        if neg is None:                     # (translations alone share their 3x3)
            linear = st.matrix[:3, :3]
            neg = self._linear_mirrors.get(linear.tobytes())
            if neg is None:
                neg = self._linear_mirrors[linear.tobytes()] = bool(np.linalg.det(linear) < 0)
            self._det_negative[id(st.matrix)] = neg
        return neg

    def _uv_transform(self, st, uv, where):
        """Corner texture coordinates under the state's Texture2Transform; values the
        device cannot hold (NaN, infinite, past MAX_COORDINATE) become 0, with a warning."""
        if uv is None:
            return uv
        if not np.allclose(st.tex_matrix, np.eye(3)):
            h = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1)
            uv = (h @ st.tex_matrix.T)[..., :2]
        ok = np.abs(uv) <= math3d.MAX_COORDINATE          # False for NaN too
        if not ok.all():
            self._warn_texcoord_values(where)
            uv = np.where(ok, uv, 0.0)
        return uv

    def _chunk(self, chunk, st, world, tris, corner_normals, corner_uv, corner_mat, tri_mat,
               cull, faces, where, ordering=None):
        """One shape's triangles as a _Block (None when none are left)."""
        finite = _coords_ok(world)
        if not finite.all():
            ok = finite[tris].all(axis=1)
            if not ok.all():                  # (a point no triangle uses is no loss)
                self._warn_coords(where, int((~ok).sum()))
            keep = np.flatnonzero(ok)
            tris, faces = tris[keep], faces[keep]
            tri_mat, corner_mat = tri_mat[keep], corner_mat[keep]
            corner_normals = None if corner_normals is None else corner_normals[keep]
            corner_uv = None if corner_uv is None else corner_uv[keep]
            world = np.where(finite[:, None], world, 0.0)
        if len(tris) == 0:
            return None
        ordering = st.vertex_ordering if ordering is None else ordering
        if (ordering == "CLOCKWISE") != self._mirrors(st):
            perm = [0, 2, 1]
            tris = tris[:, perm]
            corner_mat = corner_mat[:, perm]
            corner_normals = None if corner_normals is None else corner_normals[:, perm]
            corner_uv = None if corner_uv is None else corner_uv[:, perm]
        if st.texture >= 0 and corner_uv is None:
            corner_uv = np.zeros(tris.shape + (2,))
        t = len(tris)
        return _Block(positions=world, pos_chunk=np.full(len(world), chunk), tris=tris,
                      tri_chunk=np.full(t, chunk), faces=faces, normals=corner_normals,
                      uv=self._uv_transform(st, corner_uv, where) if st.texture >= 0 else None,
                      corner_material=corner_mat, tri_material=tri_mat,
                      tri_texture=np.full(t, st.texture),
                      tri_mask=np.full(t, self._light_mask(st), np.uint64),
                      tri_cull=np.full(t, cull), tri_crease=np.full(t, st.crease_angle))

    def _warn_coords(self, where, dropped):
        self.log.warn("nonfinite", f"{where}: coordinates that are NaN, infinite or beyond "
                      f"{math3d.MAX_COORDINATE:g}; {dropped} triangles dropped")

    def _warn_texcoord_values(self, where):
        self.log.warn("texcoord-values", f"{where}: texture coordinates that are NaN, "
                      f"infinite or beyond {math3d.MAX_COORDINATE:g}; those take 0")

    def _warn_normal_index(self, where, n_normals):
        self.log.warn("normalindex", f"{where}: normal index out of range "
                      f"(there are {n_normals} normals); normals generated")

    def _warn_normal_values(self, where):
        self.log.warn("normal-values", f"{where}: normals that are NaN or infinite; "
                      "normals generated")

    def _warn_triangulate(self, where):
        """The warn callback of triangulate for one shape: it gets a message fragment with
        a count; one warning kind per kind of message, whatever the count."""
        def warn(message):
            words = str(message).split()
            self.log.warn(("triangulate",) + tuple(w for w in words if not w.isdigit()),
                          f"{where}: {message}")
        return warn

    def _valid_coord_index(self, node, st, where):
        """coordIndex with the faces holding a bad index dropped (with a warning)."""
        ci = np.asarray(node.fields.get("coordIndex", _DEFAULT_COORD_INDEX), dtype=np.int64)
        n_coords = len(st.coords)
        bad = (ci >= n_coords) | (ci < -1)
        if bad.any():
            # drop every face holding a bad index
            face_of = np.cumsum(np.r_[0, (ci < 0)[:-1]])
            bad_faces = np.unique(face_of[bad])
            self.log.warn("coordindex", f"{where}: IndexedFaceSet coordIndex "
                          f"{int(ci[bad][0])} out of range (there are {n_coords} points); "
                          f"{len(bad_faces)} faces skipped")
            ci = ci.copy()
            drop = np.isin(face_of, bad_faces) & (ci >= 0)
            ci[drop] = -1
            ci[bad] = -1
        return ci

    def _corner_materials(self, node, st, tris, tri_c, faces):
        """(T, 3) scene material of each corner, by the state's MaterialBinding."""
        n_mat = self.material_count(st.material)
        binding = st.material_binding
        if n_mat == 1 or binding not in ("PER_FACE", "PER_PART", "PER_FACE_INDEXED",
                                         "PER_PART_INDEXED", "PER_VERTEX",
                                         "PER_VERTEX_INDEXED"):
            return np.full(tris.shape, self._material(st.material, 0), np.int64)
        mi, mi_given = index_list(node.fields, "materialIndex")
        corner_m = np.clip(corner_indices(material_mode(binding, mi_given), len(tris), tris,
                                          tri_c, faces, mi, 0, len(mi)), 0, n_mat - 1)
        ids = {int(m): self._material(st.material, int(m)) for m in np.unique(corner_m)}
        lut = np.zeros(int(corner_m.max()) + 1, np.int64)
        for k, v in ids.items():
            lut[k] = v
        return lut[corner_m]

    def face_set(self, chunk, node, st):
        """One IndexedFaceSet built alone (a texture, bad indices, an instance's
        template): a _Block or None."""
        where = _At(node)
        f = node.fields
        ci = self._valid_coord_index(node, st, where)
        coords = st.coords
        world = math3d.transform_points(st.matrix, coords)
        tri_c, faces, n_faces = triangulate(ci, world, warn=self._warn_triangulate(where))
        if len(tri_c) == 0:
            return None
        tris = ci[tri_c]                               # coordinate indices
        corner_mat = self._corner_materials(node, st, tris, tri_c, faces)

        # normals: given (Normal + NormalBinding) or generated from the crease angle
        corner_n = None
        if st.normals is not None and len(st.normals):
            ni, indexed = index_list(f, "normalIndex")
            sel = corner_indices(normal_mode(st.normal_binding, indexed), len(tris), tris,
                                  tri_c, faces, ni, 0, len(ni))
            if sel.min() < 0 or sel.max() >= len(st.normals):
                self._warn_normal_index(where, len(st.normals))
            else:
                corner_n = math3d.transform_normals(st.matrix, st.normals[sel.reshape(-1)]) \
                    .reshape(-1, 3, 3)
                if not np.isfinite(corner_n).all():
                    self._warn_normal_values(where)
                    corner_n = None

        # texture coordinates: given, or the spec's default from the bounding box
        corner_uv = None
        if st.texture >= 0:
            tc = st.tex_coords
            if tc is not None and len(tc):
                tci, indexed = index_list(f, "textureCoordIndex")
                sel = corner_indices(BY_ENTRY_INDEX if indexed else BY_VERTEX, len(tris),
                                      tris, tri_c, None, tci, 0, len(tci))
                corner_uv = tc[np.clip(sel, 0, len(tc) - 1)]
            else:
                corner_uv = _default_uv(coords[tris], np.zeros(1, np.intp))
        return self._chunk(chunk, st, world, tris, corner_n, corner_uv, corner_mat,
                           corner_mat[:, 0], _culls(st), faces, where)

    def _primitive_use(self, chunk, node, st):
        """What a primitive shape needs, looked up once per kind of primitive: (chunk, node,
        state, mesh, per-triangle scene materials, normal matrix), or None when it draws
        nothing.  Materials get their numbers here, in the traversal's order."""
        k = node.kind
        key = self._primitive_keys.get(id(node), False)
        if key is False:                          # a node's sizes are checked once
            key = self._primitive_keys[id(node)] = _primitive_key(node)
        if key is None:
            self.log.warn(("size", k), f"{node.filename}:{node.line}: {k} with a size that "
                          "is not positive and finite draws nothing")
            return None
        dims, parts = key[1], key[2]
        mesh = self._meshes.get(key)              # many primitives share a tessellation
        if mesh is None:
            mesh = self._meshes[key] = self._tessellated(key)
        if len(mesh.tris) == 0:
            return None
        matrix_key = st.matrix[:3, :3].tobytes()     # (what the normal matrix depends on)
        normal_m = self._normal_matrices.get(matrix_key)
        if normal_m is None:
            normal_m = self._normal_matrices[matrix_key] = math3d.normal_matrix(st.matrix)
        per_part = st.material_binding in ("PER_PART", "PER_FACE", "PER_PART_INDEXED",
                                           "PER_FACE_INDEXED")
        # (the parts of a kind's triangles are the same at every size)
        mat_key = (id(st.material), per_part, key[0], key[2], len(mesh.part))
        tri_mat = self._primitive_materials.get(mat_key)
        if tri_mat is None:
            part = mesh.part
            n_mat = self.material_count(st.material)
            m = np.clip(part, 0, n_mat - 1) if per_part else np.zeros_like(part)
            ids = {int(v): self._material(st.material, int(v)) for v in np.unique(m)}
            tri_mat = np.array([ids[int(v)] for v in m], np.int64)
            self._primitive_materials[mat_key] = tri_mat
        return _PrimitiveUse(chunk, node, st, mesh, tri_mat, normal_m)

    def _tessellated(self, key):
        """The _Mesh of a primitive of ``key`` (kind, sizes, parts).  A Cube's corners are
        its unit cube's (each coordinate +-1) times half its sizes and a Sphere's points
        its unit sphere's times its radius, the values cube() and sphere() give; so the
        unit mesh's triangles, normals and texture coordinates serve every size."""
        kind, dims, parts = key
        if kind in ("Cube", "Sphere"):
            unit_key = (kind, (2.0, 2.0, 2.0) if kind == "Cube" else (1.0,), parts)
            unit = self._meshes.get(unit_key)
            if unit is None:
                unit = self._meshes[unit_key] = _Mesh(unit_key, *(cube() if kind == "Cube"
                                                                   else sphere()))
            if dims == unit_key[1]:
                return unit
            scale = np.array([d / 2 for d in dims]) if kind == "Cube" else dims[0]
            return unit._replace(key=key, positions=unit.positions * scale)
        return _Mesh(key, *(cone(*dims, parts) if kind == "Cone" else
                            cylinder(*dims, parts)))

    def _primitive_group_key(self, use):
        """What the uses of one group of :meth:`_primitive_groups` share: the kind and parts
        (whose tessellation, at any size, has the same triangles, parts and texture
        coordinates), which of its triangles share a material (so its vertices split by
        material alike), texture, lights and winding.  Positions, normals and material
        numbers are each use's own."""
        st, (kind, _, parts) = use.state, use.mesh.key
        pattern = self._material_patterns.get(id(use.tri_material))
        if pattern is None:                 # (the arrays are kept by _primitive_materials)
            tri_mat = use.tri_material
            pattern = self._material_patterns[id(tri_mat)] = len(tri_mat) if \
                (tri_mat == tri_mat[0]).all() else \
                _first_seen(tri_mat)[1].astype(np.int64).tobytes()
        return (kind, parts, len(use.mesh.positions), pattern, st.texture,
                self._light_mask(st), self._mirrors(st),
                st.tex_matrix.tobytes() if st.texture >= 0 else None)

    def _primitive_groups(self, uses):
        """Primitive uses grouped by all but their transform, sizes and material numbers
        (see :meth:`_primitive_group_key`): (_Blocks for _finish, finished parts).  A group
        whose every use lies within the device's range is finished at once (see
        :meth:`_primitive_part`); uses past it are built one by one, with their warnings."""
        groups = {}
        for use in uses:
            groups.setdefault(self._primitive_group_key(use), []).append(use)
        for key in list(groups):            # (the same topology, checked once per mesh)
            group = groups[key]
            first = group[0].mesh
            for mesh in {id(u.mesh): u.mesh for u in group}.values():
                if mesh is not first and not all(
                        a is b or np.array_equal(a, b) for a, b in
                        ((mesh.tris, first.tris), (mesh.part, first.part), (mesh.uv, first.uv))):
                    del groups[key]         # by tessellation then
                    for use in group:
                        groups.setdefault(key + (use.mesh.key,), []).append(use)
                    break
        blocks, parts = [], []
        for group in groups.values():
            world, normals = self._primitive_transforms(group)
            ok = _coords_ok(world.reshape(-1, 3)).reshape(len(group), -1).all(axis=1)
            if ok.all():
                parts.append(self._primitive_part(group, world, normals))
                continue
            for i, use in enumerate(group):
                block = self._primitive_block(use, world[i], normals[i])
                if block is not None:
                    blocks.append(block)
        return blocks, parts

    @staticmethod
    def _primitive_transforms(group):
        """(n, P, 3) positions and normals of the uses of one tessellation: one stacked
        matrix product each, whose every use gets the bits its own product would give."""
        meshes = {id(u.mesh): u.mesh for u in group}
        if len(meshes) == 1:
            mesh = group[0].mesh
            positions, normals = mesh.positions[None], mesh.normals[None]
        else:                               # sizes differ: each use its own points
            positions = np.stack([u.mesh.positions for u in group])
            normals = np.stack([u.mesh.normals for u in group])
        matrices = np.stack([u.state.matrix for u in group])
        linear = np.ascontiguousarray(np.transpose(matrices[:, :3, :3], (0, 2, 1)))
        normal_t = np.ascontiguousarray(np.transpose(np.stack([u.normal_matrix for u in group]),
                                                     (0, 2, 1)))
        with np.errstate(all="ignore"):
            return (np.matmul(positions, linear) + matrices[:, None, :3, 3],
                    np.matmul(normals, normal_t))

    def _primitive_part(self, group, world, normals):
        """Finished arrays (as :meth:`_finish` gives) of primitive uses that share all but
        their transform.  A primitive's corners take their normal and texture coordinate
        from their vertex, so sharing vertices depends only on (vertex, material): the
        vertices, found once, are those _finish's sharing would find for each use."""
        st, mesh, tri_mat = group[0].state, group[0].mesh, group[0].tri_material
        n, n_tri = len(group), len(mesh.tris)
        # primitives are counter-clockwise whatever ShapeHints say, solid with all parts
        local = mesh.tris[:, [0, 2, 1]] if self._mirrors(st) else mesh.tris
        corner_vertex = local.reshape(-1)
        uniq, inverse = _unique_rows(np.column_stack([corner_vertex, np.repeat(tri_mat, 3)])
                                     .astype(np.float64))
        src = uniq[:, 0].astype(np.int64)                      # (V,) mesh vertex per vertex
        n_v = len(src)
        _, first = np.unique(inverse, return_index=True)       # each vertex's first corner
        if all(u.tri_material is tri_mat for u in group):
            tri_out, vertex_mat = np.tile(tri_mat, n), np.tile(uniq[:, 1].astype(np.int64), n)
        else:   # the uses' own numbers, in the places the first use's pattern gives them
            mats = np.stack([u.tri_material for u in group])            # (n, T)
            tri_out = mats.reshape(-1)
            vertex_mat = np.repeat(mats, 3, axis=1)[:, first].reshape(-1)
        uv_out = None
        if st.texture >= 0:
            corner_uv = self._uv_transform(st, mesh.uv[local], _At(group[0].node))
            uv_out = np.tile(corner_uv.reshape(-1, 2)[first] + 0.0, (n, 1))
        chunks = np.array([u.chunk for u in group])
        out_tris = (inverse.reshape(-1, 3)[None]
                    + (np.arange(n) * n_v)[:, None, None]).reshape(-1, 3)
        t = n * n_tri
        return dict(positions=world[:, src].reshape(-1, 3),
                    normals=normals[:, src].reshape(-1, 3) + 0.0,
                    vertex_material=vertex_mat, uv=uv_out,
                    triangles=out_tris, v_chunk=np.repeat(chunks, n_v),
                    tri_chunk=np.repeat(chunks, n_tri), tri_material=tri_out,
                    tri_texture=np.full(t, st.texture),
                    tri_mask=np.full(t, self._light_mask(st), np.uint64),
                    tri_cull=np.full(t, _primitive_solid(mesh.key)))

    def _primitive_block(self, use, world, normals):
        """A _Block of one primitive use, for _finish (a use past the device's range drops
        its triangles there, with a warning)."""
        st, tris, tri_mat = use.state, use.mesh.tris, use.tri_material
        return self._chunk(use.chunk, st, world, tris, normals[tris],
                           use.mesh.uv[tris] if st.texture >= 0 else None,
                           np.repeat(tri_mat[:, None], 3, axis=1), tri_mat,
                           _primitive_solid(use.mesh.key),
                           np.arange(len(tris)), _At(use.node), ordering="COUNTERCLOCKWISE")

    # -- many small face sets at once ----------------------------------------------------
    def _batch_face_sets(self, batch, groups=None, lists=None):
        """Face sets (chunk, node, state) without textures, triangulated
        together: a _Batch (None for none) holding, per shape, what face_set computes for
        it alone (and ``states``, the shapes' states, and ``groups``, their _Groups), and
        the list of the shapes that must be built alone (bad indices).
        ``groups``: the _Groups of the batch's states, when known; ``lists``: the shapes'
        coordIndex arrays (int64), their lengths and the arrays joined, when known.  The
        shapes' arrays are joined by their bytes (several times faster than np.concatenate
        for thousands of small arrays) where they are C-contiguous arrays of one dtype."""
        alone = []
        states = list(map(_STATE, batch))
        if groups is None:
            groups = _Groups(states)
        if lists is not None:
            cis, n_ci, ci_all = lists
        else:
            cis = list(map(dict.get, map(_FIELDS, map(_NODE, batch)),
                           itertools.repeat("coordIndex"),
                           itertools.repeat(_DEFAULT_COORD_INDEX)))
            if set(map(type, cis)) != {np.ndarray} or \
                    set(map(_DTYPE_NDIM, cis)) != {(_INT64, 1)}:
                cis = [np.asarray(ci, np.int64).reshape(-1) for ci in cis]
            n_ci = np.fromiter(map(len, cis), np.int64, len(cis))
            ci_all = None
        worlds = list(map(_COORDS, states))
        n_co = np.fromiter(map(len, worlds), np.int64, len(batch))
        if len(batch) == 1:
            done, alone = self._single_face_set(batch, cis[0], n_ci, n_co)
            if done is not None:
                done.groups, done.states = groups, states
            return done, alone
        if ci_all is None:
            ci_all = _joined(cis, _INT64, n_ci.sum())
        # bad indices: past the shape's points, or below -1 (per shape, by its extremes)
        has_ci = n_ci > 0
        ci_start = np.cumsum(n_ci) - n_ci
        bad_rec = np.zeros(len(batch), bool)
        if len(ci_all):
            starts = ci_start[has_ci]
            bad_rec[has_ci] = ((np.maximum.reduceat(ci_all, starts) >= n_co[has_ci])
                               | (np.minimum.reduceat(ci_all, starts) < -1))
        if bad_rec.any():                   # built alone, which drops the bad faces
            alone = [b for b, x in zip(batch, bad_rec.tolist()) if x]
            keep = ~bad_rec
            kept = np.flatnonzero(keep).tolist()
            batch = [batch[i] for i in kept]
            states = [states[i] for i in kept]
            cis = [cis[i] for i in kept]
            worlds = [worlds[i] for i in kept]
            n_ci, n_co, has_ci = n_ci[keep], n_co[keep], has_ci[keep]
            groups = groups.subset(keep)
            ci_all = _joined(cis, _INT64, n_ci.sum())
            ci_start = np.cumsum(n_ci) - n_ci
        if not batch:
            return None, alone
        # positions: the identity transform leaves a point as it is but for -0.0, which
        # transform_points' added zero translation turns to 0.0
        ident_of = [st.identity for st in groups.states]
        if all(ident_of):
            world = _joined(worlds, _FLOAT64, 3 * n_co.sum()).reshape(-1, 3)
            np.add(world, 0.0, out=world)
        else:
            ident = groups.spread(ident_of, bool)
            worlds = math3d.transform_point_sets(worlds, [None if i else item[2].matrix
                                                          for item, i in zip(batch,
                                                                             ident.tolist())])
            world = _joined(worlds, _FLOAT64, 3 * n_co.sum()).reshape(-1, 3)
            if ident.any():
                np.add(world, 0.0, out=world, where=np.repeat(ident, n_co)[:, None])
        co_off = np.cumsum(n_co) - n_co
        # one coordIndex: each shape's indices moved past the points before it, each shape
        # closed by a -1 (its own last entry, or one put after it)
        n = len(ci_all)
        ends = ci_start + n_ci - 1
        closed = bool(has_ci.all()) and bool((ci_all[ends] < 0).all())
        if closed:
            ci_full = ci_all + np.repeat(co_off, n_ci)
            np.copyto(ci_full, -1, where=ci_all < 0)
        else:
            rec_of = np.repeat(np.arange(len(batch)), n_ci)
            ci_full = np.full(n + len(batch), -1, np.int64)
            ci_full[np.arange(n) + rec_of] = np.where(ci_all >= 0, ci_all + co_off[rec_of], -1)
            ci_start = np.cumsum(n_ci + 1) - (n_ci + 1)
        warned = []
        tri_c, faces, _ = triangulate(ci_full, world, warn=warned.append)
        if warned:                          # say which shapes: triangulate them one by one
            for item, ci, w in zip(batch, cis, worlds):
                where = _At(item[1])
                triangulate(ci, w + 0.0 if item[2].identity else w,
                            warn=self._warn_triangulate(where))
        # face numbers -> shapes: faces are numbered over the non-empty ones in order
        nonneg = ci_full >= 0
        face_start = np.flatnonzero(nonneg & ~np.r_[False, nonneg[:-1]])
        face_base = np.searchsorted(face_start, ci_start)
        face_rec = np.repeat(np.arange(len(batch)), np.diff(np.r_[face_base, len(face_start)]))
        tri_rec = face_rec[faces]
        return _Batch(batch=batch, world=world, n_co=n_co, co_off=co_off, ci_start=ci_start,
                      face_base=face_base, tris=ci_full[tri_c], tri_c=tri_c, faces=faces,
                      tri_rec=tri_rec, groups=groups, states=states,
                      bounds=np.r_[0, np.cumsum(np.bincount(tri_rec, minlength=len(batch)))]), \
            alone

    def _single_face_set(self, batch, ci, n_ci, n_co):
        """_batch_face_sets for a batch of one shape (a big mesh, typically): its own
        coordIndex and positions serve as the batch's, without the joined copies."""
        item = batch[0]
        st = item[2]
        if len(ci) and (int(ci.max()) >= n_co[0] or int(ci.min()) < -1):
            return None, batch              # built alone, which drops the bad faces
        # the identity leaves a point as it is but for -0.0, which transform_points' added
        # zero translation turns to 0.0; without a -0.0 the points are used as they are
        # (nothing writes into a shape's positions), unless they are a part of a larger
        # array (small lists are parsed together), which the Scene would keep alive
        coords = st.coords
        whole = coords.base is None or coords.base.nbytes == coords.nbytes
        if not st.identity:
            world = math3d.transform_points(st.matrix, coords)
        elif not whole or (np.signbit(coords) & (coords == 0)).any():
            world = coords + 0.0
        else:
            world = coords
        tri_c, faces, _ = triangulate(ci, world, warn=self._warn_triangulate(_At(item[1])))
        zero = np.zeros(1, np.int64)
        return _Batch(batch=batch, world=world, n_co=n_co, co_off=zero, ci_start=zero,
                      face_base=zero, tris=_vertex_indices(ci, tri_c, len(world)),
                      tri_c=tri_c, faces=faces,
                      tri_rec=np.broadcast_to(np.intp(0), (len(tri_c),)),
                      bounds=np.array([0, len(tri_c)], np.int64)), []

    def _batch_normals(self, b):
        """((T, 3, 3) corner normals, (T,) whether given) of the triangulated batch ``b``:
        what face_set gives each shape alone, for the shapes with a Normal node at once
        (the others' rows 0, not given); (None, None) when none has one.  A shape whose
        normal indices fall outside its normals, or whose normals turn out not finite,
        has them generated, with face_set's warning.  Under a transform whose normal
        matrix is exactly the identity a normal is its value (plus 0.0: the product with
        the identity differs from it in zero signs alone, which the vertices drop); under
        another the shape's normals go through math3d.transform_normals as one array, as
        face_set has them (the product's rounding depends on the array's length)."""
        of = b.groups
        has_group = [st.normals is not None and len(st.normals) > 0 for st in of.states]
        if not any(has_group):
            return None, None
        rows = np.flatnonzero(of.spread(has_group, bool)).tolist()
        states = [b.states[r] for r in rows]
        nodes = [b.batch[r][1] for r in rows]
        n_rows = len(b.batch)
        # each shape's normals and normalIndex joined, with where each starts
        all_normals, normal_at, n_normals = _rows_joined([st.normals for st in states], rows,
                                                         n_rows, _FLOAT64, 3)
        all_index, index_at, n_index, indexed = _rows_index(nodes, "normalIndex", rows, n_rows)
        # the mode of each shape: its group's binding, and whether it gives a normalIndex
        bindings = [st.normal_binding for st in of.states]
        modes = np.where(indexed,
                         of.spread([normal_mode(nb, True) for nb in bindings], np.int64),
                         of.spread([normal_mode(nb, False) for nb in bindings], np.int64))
        # the triangles of those shapes (a slice where they are all), with their corners
        # counted within their shape (as they are in a batch of one shape)
        tri_rec, one = b.tri_rec, n_rows == 1
        if len(rows) == n_rows:
            picked, rec = slice(None), tri_rec
        else:
            tri_has = np.zeros(n_rows, bool)
            tri_has[rows] = True
            picked = np.flatnonzero(tri_has[tri_rec])
            rec = tri_rec[picked]
        tri_modes = modes[rec]
        if len(tri_modes) and (tri_modes == tri_modes[0]).all():
            tri_modes = int(tri_modes[0])            # one mode: no masks
        need = {tri_modes} if np.ndim(tri_modes) == 0 else set(np.unique(tri_modes).tolist())

        def local(values, offsets, wanted):
            if not need & wanted:
                return None
            v = values[picked]
            return v if one else v - (offsets[rec][:, None] if v.ndim == 2 else offsets[rec])
        sel = corner_indices(tri_modes, len(rec), local(b.tris, b.co_off, {BY_VERTEX}),
                              local(b.tri_c, b.ci_start, {BY_ENTRY_INDEX}),
                              local(b.faces, b.face_base, {BY_FACE, BY_FACE_INDEX}),
                              all_index, 0 if one else index_at[rec],
                              int(n_index[0]) if one else n_index[rec])
        if one:
            bad_index = np.array([bool(sel.size) and (int(sel.min()) < 0 or
                                                      int(sel.max()) >= int(n_normals[0]))])
        else:
            out_of_range = ((sel < 0) | (sel >= n_normals[rec][:, None])).any(axis=1)
            bad_index = np.bincount(rec[out_of_range], minlength=n_rows) > 0
        ok = ~bad_index[rec]
        if not ok.all():
            at = np.arange(len(tri_rec))[picked] if isinstance(picked, slice) else picked
            picked, rec, sel = at[ok], rec[ok], sel[ok]
        raw = np.take(all_normals, sel if one else sel + normal_at[rec][:, None], axis=0)
        del sel
        # whether each matrix (an object the states share, never changed in place) moves
        # normals, worked out once per matrix
        moves, identity = {}, np.eye(3).tobytes()
        for m in {id(st.matrix): st.matrix for st in states}.values():
            moves[id(m)] = math3d.normal_matrix(m).tobytes() != identity
        moved = [r for r, st in zip(rows, states) if moves[id(st.matrix)]]
        if moved:                            # shape by shape, as face_set has them
            lo = np.searchsorted(rec, moved)
            hi = np.searchsorted(rec, moved, side="right")
            for r, a, z in zip(moved, lo.tolist(), hi.tolist()):
                if z > a:
                    raw[a:z] = math3d.transform_normals(
                        b.states[r].matrix, raw[a:z].reshape(-1, 3)).reshape(-1, 3, 3)
        np.add(raw, 0.0, out=raw)
        finite = np.isfinite(raw).all(axis=(1, 2))
        bad_values = np.bincount(rec[~finite], minlength=n_rows) > 0
        del finite
        for r in np.flatnonzero(bad_index | bad_values).tolist():     # in the shapes' order
            where = _At(b.batch[r][1])
            if bad_index[r]:
                self._warn_normal_index(where, int(n_normals[r]))
            else:
                self._warn_normal_values(where)
        if isinstance(picked, slice):        # every triangle's own
            corner_n = raw
        else:
            corner_n = np.zeros((len(tri_rec), 3, 3))
            corner_n[picked] = raw
        del raw
        given = np.zeros(len(tri_rec), bool)
        given[picked] = ~bad_values[rec]
        if bad_values.any():
            corner_n[~given] = 0.0
        return corner_n, given

    def _batch_uv(self, b):
        """((T, 3, 2) corner texture coordinates, (T,) textures) of the triangulated batch
        ``b``: what face_set gives each textured shape alone (given TextureCoordinate2
        points through textureCoordIndex, or the spec's default from the shape's bounding
        box), before the Texture2Transform (see :meth:`_batch_uv_transform`); the rows of
        the other shapes 0, texture -1.  (None, None) when no shape is textured."""
        of = b.groups
        textures = [st.texture for st in of.states]
        if max(textures) < 0:
            return None, None
        row_texture = of.spread(textures, np.int64)
        rows = np.flatnonzero(row_texture >= 0).tolist()
        n_rows = len(b.batch)
        tri_rec = b.tri_rec
        tri_texture = row_texture[tri_rec]
        uv = np.zeros((len(tri_rec), 3, 2))
        states = [b.states[r] for r in rows]
        given = [st.tex_coords is not None and len(st.tex_coords) > 0 for st in states]
        for has_coords in (True, False):
            part = [r for r, g in zip(rows, given) if g == has_coords]
            if not part:
                continue
            is_part = np.zeros(n_rows, bool)
            is_part[part] = True
            picked = np.flatnonzero(is_part[tri_rec])
            if len(picked) == 0:            # (shapes whose faces made no triangles)
                continue
            rec = tri_rec[picked]
            tris = b.tris[picked] - b.co_off[rec][:, None]
            part_states = [b.states[r] for r in part]
            if has_coords:
                # the corners' points: by coordinate index, or through textureCoordIndex
                # (clipped to the points, an entry past the list's end taking its last)
                all_tc, tc_at, n_tc = _rows_joined([st.tex_coords for st in part_states], part,
                                                   n_rows, _FLOAT64, 2)
                all_index, index_at, n_index, indexed = _rows_index(
                    [b.batch[r][1] for r in part], "textureCoordIndex", part, n_rows)
                modes = np.where(indexed[rec], BY_ENTRY_INDEX, BY_VERTEX)
                sel = corner_indices(modes, len(rec), tris,
                                      b.tri_c[picked] - b.ci_start[rec][:, None], None,
                                      all_index, index_at[rec], n_index[rec])
                sel = np.clip(sel, 0, n_tc[rec][:, None] - 1)
                uv[picked] = all_tc[sel + tc_at[rec][:, None]]
            else:
                all_co, co_at, _ = _rows_joined([st.coords for st in part_states], part,
                                                n_rows, _FLOAT64, 3)
                uv[picked] = _default_uv(all_co[tris + co_at[rec][:, None]],
                                         np.flatnonzero(np.r_[True, rec[1:] != rec[:-1]]))
        return uv, tri_texture

    def _batch_uv_transform(self, b, uv, tri_rec):
        """``uv`` (the batch's corner texture coordinates, its triangles' shapes
        ``tri_rec``, after the faces past the device's range were dropped and the
        windings flipped) under each textured shape's Texture2Transform, as _uv_transform
        has them for a shape alone: a shape's coordinates through the matrix as one array
        (the product's rounding depends on the array), values the device cannot hold 0,
        with a warning per shape."""
        of = b.groups
        eye, moves = np.eye(3), {}            # per matrix (shared by states, never changed)
        for st in of.states:
            if st.texture >= 0 and id(st.tex_matrix) not in moves:
                moves[id(st.tex_matrix)] = not np.allclose(st.tex_matrix, eye)
        moving = [st.texture >= 0 and moves[id(st.tex_matrix)] for st in of.states]
        textured = of.spread([st.texture >= 0 for st in of.states], bool)
        if any(moving):
            rows = np.flatnonzero(of.spread(moving, bool)).tolist()
            lo = np.searchsorted(tri_rec, rows)
            hi = np.searchsorted(tri_rec, rows, side="right")
            for r, a, z in zip(rows, lo.tolist(), hi.tolist()):
                if z > a:
                    part = uv[a:z]
                    h = np.concatenate([part, np.ones(part.shape[:-1] + (1,))], axis=-1)
                    uv[a:z] = (h @ b.states[r].tex_matrix.T)[..., :2]
        ok = np.abs(uv) <= math3d.MAX_COORDINATE          # False for NaN too
        if not ok.all():
            bad = ~ok.all(axis=(1, 2))
            bad_rows = np.bincount(tri_rec[bad], minlength=len(b.batch)) > 0
            for r in np.flatnonzero(bad_rows & textured).tolist():
                self._warn_texcoord_values(_At(b.batch[r][1]))
            uv = np.where(ok, uv, 0.0)
        return uv

    def _batch_block(self, b, mats, special, flip, cull, mask, crease):
        """The _Block of a triangulated batch, given per shape its scene material (or
        its (T, 3) corner materials in ``special``), mirroring, culling, light mask and
        crease angle."""
        counts = np.diff(b.bounds)
        tris, faces, tri_rec = b.tris, b.faces, b.tri_rec
        corner_n, given = self._batch_normals(b)
        uv, tri_texture = self._batch_uv(b)
        if special:
            corner_mat = np.repeat(np.repeat(mats, counts)[:, None], 3, axis=1)
            for r, cm in special.items():
                corner_mat[b.bounds[r]:b.bounds[r + 1]] = cm
        else:                       # a material per triangle: its corners share it (a view)
            corner_mat = np.broadcast_to(_per_triangle(mats, np.int64, tri_rec)[:, None],
                                         (len(tris), 3))
        world = b.world
        finite = _coords_ok(world)
        if not finite.all():
            ok = finite[tris].all(axis=1)
            dropped = np.bincount(tri_rec[~ok], minlength=len(counts))
            for r in np.flatnonzero(dropped):
                node = b.batch[r][1]
                self._warn_coords(f"{node.filename}:{node.line}", int(dropped[r]))
            keep = np.flatnonzero(ok)
            tris, faces, tri_rec, corner_mat = tris[keep], faces[keep], tri_rec[keep], \
                corner_mat[keep]
            if given is not None:
                corner_n, given = corner_n[keep], given[keep]
            if uv is not None:
                uv, tri_texture = uv[keep], tri_texture[keep]
            world = np.where(finite[:, None], world, 0.0)
        if all(flip):
            tris = tris[:, [0, 2, 1]]
            if special:
                corner_mat = corner_mat[:, [0, 2, 1]]
            if given is not None:
                corner_n = corner_n[:, [0, 2, 1]]
            if uv is not None:
                uv = uv[:, [0, 2, 1]]
        elif any(flip):
            rows = np.flatnonzero(np.asarray(flip)[tri_rec])
            tris = tris.copy()
            tris[rows] = tris[rows][:, [0, 2, 1]]
            if special:             # (else each row's corners share one material)
                corner_mat[rows] = corner_mat[rows][:, [0, 2, 1]]
            if given is not None:
                corner_n[rows] = corner_n[rows][:, [0, 2, 1]]
            if uv is not None:
                uv[rows] = uv[rows][:, [0, 2, 1]]
        if uv is not None:
            uv = self._batch_uv_transform(b, uv, tri_rec)
        chunk_ids = np.array(list(map(_CHUNK, b.batch)))
        pos_chunk = (np.broadcast_to(chunk_ids, (len(world),)) if len(chunk_ids) == 1
                     else np.repeat(chunk_ids, b.n_co))
        return _Block(positions=world, pos_chunk=pos_chunk, tris=tris,
                      tri_chunk=_per_triangle(chunk_ids, np.int64, tri_rec), faces=faces,
                      normals=corner_n, given=given, uv=uv, corner_material=corner_mat,
                      tri_material=corner_mat[:, 0],
                      tri_texture=np.broadcast_to(np.int64(-1), (len(tris),))
                      if tri_texture is None else tri_texture,
                      tri_mask=_per_triangle(mask, np.uint64, tri_rec),
                      tri_cull=_per_triangle(cull, bool, tri_rec),
                      tri_crease=_per_triangle(crease, np.float64, tri_rec))

    # -- the flattened scene -------------------------------------------------------------
    def scene(self, name):
        with np.errstate(all="ignore"), collector.paused():
            return self._scene(name)

    def _blocks(self):
        """Every shape as _Blocks, chunk number = record number (the traversal's order)."""
        batch = []
        instanced = self._instanced()
        nodes, states = zip(*self.records) if self.records else ((), ())
        groups = _Groups(states)
        # the budget pass's coordIndex lists, when its shapes (small face sets, no others)
        # are these, in this order; the batch holds them from here
        known = getattr(self, "_face_set_lists", None)
        self._face_set_lists = None
        if known is not None and (len(known[0]) != len(nodes)
                                  or not all(map(operator.is_, known[0], nodes))):
            known = None
        if not instanced and (known is not None or (
                set(map(_IS_A, nodes)) == {""} and set(map(_TYPE, nodes)) == {"IndexedFaceSet"})):
            # face sets only (read by C-level maps, the state's values once per group)
            batch = list(zip(range(len(nodes)), nodes, states))
        else:
            groups = known = None
            for chunk, (node, st) in enumerate(self.records):
                if (node.is_a or node.type) == "IndexedFaceSet" and chunk not in instanced:
                    batch.append((chunk, node, st))
        done, rebuilt = self._batch_face_sets(batch, groups,
                                              None if known is None else known[1:])
        alone = {item[0] for item in rebuilt}            # (bad indices: built alone)
        rows = [] if done is None else done.batch
        n_batch = len(rows)
        every = n_batch == len(self.records)       # (then the rows are the records)
        batch_chunks = range(n_batch) if every else list(map(_CHUNK, rows))
        mats, special = np.zeros(n_batch, np.int64), {}
        blocks = []
        instances, templates = [], {}
        primitive_uses = []
        text_parts = []                            # finished arrays of AsciiText records
        # materials are numbered in the traversal's order, shape by shape: the rows of the
        # batch before each other shape get theirs (as a block) before that shape does
        rows_numbered = 0
        in_batch = () if every else set(batch_chunks)
        for chunk in ([] if every else
                      [c for c in range(len(self.records)) if c not in in_batch]):
            upto = bisect.bisect_left(batch_chunks, chunk, lo=rows_numbered)
            if upto > rows_numbered:
                self._batch_materials(done, rows_numbered, upto, mats, special)
                rows_numbered = upto
            node, st = self.records[chunk]
            if chunk in instanced:
                key = instanced[chunk]
                if key not in templates:           # built once, in object space
                    obj = st.copy()
                    obj.matrix, obj.identity = np.eye(4), True
                    templates[key] = self.face_set(chunk, node, obj)
                instances.append((chunk, key, st))
            elif node.kind == "AsciiText":
                text_parts.append(self._text_part(chunk, node, st))
            elif node.kind != "IndexedFaceSet":
                use = self._primitive_use(chunk, node, st)
                if use is not None:
                    primitive_uses.append(use)
            elif chunk in alone:
                block = self.face_set(chunk, node, st)
                if block is not None:
                    blocks.append(block)
        if n_batch:
            self._batch_materials(done, rows_numbered, n_batch, mats, special)
            # per shape of the batch: what a shape alone takes from its state, worked out
            # once per group of states (culling, light mask, mirroring) and spread to the
            # shapes of the group
            of = done.groups
            flip, cull, mask, crease = [], [], [], []
            light_mask, mirrors = self._light_mask, self._mirrors
            for st in of.states:
                flip.append((st.vertex_ordering == "CLOCKWISE") != mirrors(st))
                cull.append(_culls(st))
                mask.append(light_mask(st))
                crease.append(st.crease_angle)
            block = self._batch_block(done, mats, special, of.spread(flip, bool).tolist(),
                                      of.spread(cull, bool), of.spread(mask, np.uint64),
                                      of.spread(crease, np.float64))
            if len(block.tris):
                blocks.append(block)
        prim_blocks, prim_parts = self._primitive_groups(primitive_uses)
        prim_parts.extend(part for part in text_parts if part is not None)
        blocks.extend(prim_blocks)
        return blocks, instances, templates, prim_parts

    def _batch_materials(self, done, first, end, mats, special):
        """Scene materials of the rows first:end of the batch ``done`` that have triangles,
        numbered in row order: into ``mats`` (one per row) for a row of one material, into
        ``special`` ({row: (T, 3) corner materials}) for one of several by its binding."""
        row_array = np.flatnonzero(np.diff(done.bounds[first:end + 1])) + first
        rows = row_array.tolist()
        if not rows:
            return
        of = done.groups
        states = done.states if len(rows) == len(done.batch) else \
            [done.states[r] for r in rows]
        bindings = [st.material_binding for st in of.states]
        if set(bindings) <= {"OVERALL", "DEFAULT"}:      # one material a shape: one block
            plain = [True] * len(rows)
        else:
            # each row's entries (left uncounted where its binding takes one material)
            count = self.material_count
            by_binding = of.spread([b == "OVERALL" or b == "DEFAULT" for b in bindings],
                                   bool)[rows].tolist()
            n_mat = [1 if by else count(st.material) for by, st in zip(by_binding, states)]
            plain = [n == 1 for n in n_mat]
        at = 0
        while at < len(rows):
            try:
                upto = plain.index(False, at)          # the next row of several materials
            except ValueError:
                upto = len(rows)
            if upto > at:
                mats[row_array[at:upto]] = self._first_materials(
                    list(map(_MATERIAL_NODE, states[at:upto])))
            if upto == len(rows):
                break
            # the rows of several materials from here, as one block
            several = upto
            while several < len(rows) and not plain[several]:
                several += 1
            self._batch_corner_materials(done, rows[upto:several], states[upto:several],
                                         n_mat[upto:several], special)
            at = several

    def _batch_corner_materials(self, b, rows, states, n_mat, special):
        """_corner_materials of the batch ``b``'s ``rows`` (consecutive, each with
        triangles and a Material of ``n_mat`` entries, several) at once, into ``special``:
        each corner takes the entry its binding picks (bindings.material_mode; the last past
        the end), and the entries each row uses are numbered row by row, each row's in
        increasing order, as _corner_materials numbers them, through
        :meth:`_first_materials` (which makes them one by one, with material_id's warnings,
        where a value needs one)."""
        t0, t1 = int(b.bounds[rows[0]]), int(b.bounds[rows[-1] + 1])
        rec = b.tri_rec[t0:t1]
        n_rows = rows[-1] + 1
        # each row's place in ``rows`` (the rows between have no triangles)
        place = np.zeros(n_rows, np.int64)
        place[rows] = np.arange(len(rows))
        at = place[rec]
        n_mat = np.array(n_mat, np.int64)
        all_index, index_at, n_index, indexed = _rows_index(
            [b.batch[r][1] for r in rows], "materialIndex", rows, n_rows)
        modes = np.array([material_mode(st.material_binding, bool(indexed[r]))
                          for r, st in zip(rows, states)], np.int64)[at]
        entry = corner_indices(modes, len(rec), b.tris[t0:t1] - b.co_off[rec][:, None],
                               b.tri_c[t0:t1] - b.ci_start[rec][:, None],
                               b.faces[t0:t1] - b.face_base[rec], all_index, index_at[rec],
                               n_index[rec])
        entry = np.clip(entry, 0, (n_mat[at] - 1)[:, None])
        # (row, entry) pairs, in the order _corner_materials meets them
        width = int(n_mat.max())
        pairs, inverse = np.unique(at[:, None] * width + entry, return_inverse=True)
        row_of, entry_of = np.divmod(pairs, width)
        nodes = [states[k].material for k in row_of.tolist()]
        ids = np.array(self._first_materials(nodes, entry_of.tolist()), np.int64)
        corner = ids[inverse.reshape(-1)].reshape(-1, 3)
        for r in rows:                       # (views of the block)
            special[r] = corner[int(b.bounds[r]) - t0:int(b.bounds[r + 1]) - t0]

    def _instanced(self):
        """{chunk: cache key} of the face sets built once and transformed per use: at least
        INSTANCE_MIN_CORNERS coordIndex entries, reached more than once under the same
        state, each use's transform a similarity (see the module docstring)."""
        keys, count = {}, {}
        if not self._shares_nodes:            # no node is reached twice
            return keys
        for chunk, (node, st) in enumerate(self.records):
            if node.kind != "IndexedFaceSet" or len(node.fields.get(
                    "coordIndex", _DEFAULT_COORD_INDEX)) < INSTANCE_MIN_CORNERS:
                continue
            if not _similarity(st.matrix):
                continue
            key = (id(node), id(st.coords), id(st.normals), id(st.tex_coords),
                   st.normal_binding, id(st.material), st.material_binding,
                   st.vertex_ordering, st.shape_type, st.crease_angle, st.texture,
                   st.tex_matrix.tobytes())
            keys[chunk] = key
            count[key] = count.get(key, 0) + 1
        return {chunk: key for chunk, key in keys.items() if count[key] > 1}

    def _scene(self, name):
        blocks, instances, templates, prim_parts = self._blocks()
        # lines and points after the triangles' materials, in the traversal's order
        line_builder = LineSetBuilder(self)
        line_parts = line_builder.parts(self.line_records)
        common = dict(materials=self.materials or [Material()], lights=self.lights,
                      cameras=self.cameras, textures=self.textures, name=name)
        uses = [(chunk, st, templates[key]) for chunk, key, st in instances
                if templates[key] is not None]
        if not blocks and not uses and not prim_parts and not line_parts:
            return Scene(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), np.int32),
                         lods=self.lods, warnings=self.log.messages(), **common)
        n_tris = (sum(len(b.tris) for b in blocks) + sum(len(t.tris) for _, _, t in uses)
                  + sum(len(p["triangles"]) for p in prim_parts)
                  + sum(len(p["prims"]) for p in line_parts))
        self._budget("max_triangles", n_tris, "triangles")
        masks = ({int(b.tri_mask[0]) for b in blocks} | {self._light_mask(st)
                                                          for _, st, _ in uses}
                 | {int(p["tri_mask"][0]) for p in prim_parts}
                 | {int(p["mask"][0]) for p in line_parts})
        scoped = len(masks) > 1 or any(
            m != (1 << min(len(self.lights), MAX_SCOPED_LIGHTS)) - 1 for m in masks)
        if len(self.lights) > MAX_SCOPED_LIGHTS and scoped:
            self.log.warn("lights", f"{len(self.lights)} lights: those past the "
                          f"{MAX_SCOPED_LIGHTS}th light every shape")
        textured = any(b.uv is not None for b in blocks + list(templates.values())
                       if b is not None) or any(p["uv"] is not None for p in prim_parts)
        parts = [self._finish(blocks, textured)] if blocks else []
        for part in prim_parts:
            if textured and part["uv"] is None:     # as _finish gives untextured shapes
                part["uv"] = np.zeros((len(part["positions"]), 2))
            parts.append(part)
        finished = {}
        for chunk, st, tmpl in uses:
            done = finished.get(id(tmpl))
            if done is None:
                done = finished[id(tmpl)] = self._finish([tmpl], textured)
            parts.append(self._instance(chunk, st, done))
        if not parts:                              # lines and points only
            out = dict(positions=np.zeros((0, 3)), normals=np.zeros((0, 3)),
                       vertex_material=np.zeros(0, np.int64), uv=None,
                       triangles=np.zeros((0, 3), np.int32), tri_material=np.zeros(0, np.int64),
                       tri_cull=np.zeros(0, bool), tri_texture=np.zeros(0, np.int64),
                       tri_mask=np.zeros(0, np.uint64), tri_chunk=np.zeros(0, np.int64))
        elif len(parts) == 1:
            out = parts[0]
        else:
            # shapes in the traversal's order: triangles and vertices sorted by chunk
            v_off = np.cumsum([0] + [len(p["positions"]) for p in parts])
            out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]
                   if k != "uv" and k != "triangles"}
            out["uv"] = np.concatenate([p["uv"] for p in parts]) if textured else None
            tris = np.concatenate([p["triangles"] + o for p, o in zip(parts, v_off)])
            if (np.diff(out["v_chunk"]) < 0).any():
                v_perm = np.argsort(out["v_chunk"], kind="stable")
                new_index = np.empty_like(v_perm)
                new_index[v_perm] = np.arange(len(v_perm))
                for k in ("positions", "normals", "vertex_material"):
                    out[k] = out[k][v_perm]
                if textured:
                    out["uv"] = out["uv"][v_perm]
                tris = new_index[tris]
            if (np.diff(out["tri_chunk"]) < 0).any():
                t_perm = np.argsort(out["tri_chunk"], kind="stable")
                for k in ("tri_material", "tri_texture", "tri_mask", "tri_cull", "tri_chunk"):
                    out[k] = out[k][t_perm]
                tris = tris[t_perm]
            out["triangles"] = tris
        lp = {}
        if line_parts:                  # their vertices follow the triangles'
            lp = join_lines_points(line_parts, len(out["positions"]))
            for k in ("positions", "normals", "vertex_material"):
                out[k] = np.concatenate([out[k], lp.pop(k)])
            if textured:
                out["uv"] = np.concatenate([out["uv"], np.zeros((len(out["positions"])
                                                                 - len(out["uv"]), 2))])
            for kind in ("line", "point"):
                mask = lp.pop(f"{kind}_mask")
                lp[f"{kind}_lights"] = mask.astype(np.uint32) if scoped else None
                if not self.lods:
                    del lp[f"{kind}_branch"]
        return Scene(out["positions"], _device_normals(out["normals"]), out["triangles"],
                     triangle_material=out["tri_material"],
                     vertex_material=out["vertex_material"].astype(np.int32),
                     triangle_cull=out["tri_cull"], uv=out["uv"] if textured else None,
                     triangle_texture=out["tri_texture"],
                     triangle_lights=(out["tri_mask"].astype(np.uint32) if scoped else None),
                     triangle_branch=self._triangle_branch(out["tri_chunk"]), lods=self.lods,
                     warnings=self.log.messages(), **lp, **common)

    def _triangle_branch(self, tri_chunk):
        """(T,) int32 LOD branch of each triangle from its chunk (record); None (all -1)
        when the scene has no LOD with a range."""
        if not self.lods:
            return None
        record_branch = np.fromiter((st.branch for _, st in self.records), np.int32,
                                    len(self.records))
        return record_branch[tri_chunk]

    def _instance(self, chunk, st, done):
        """One use of an instanced face set: its finished object-space arrays moved by the
        use's transform (normals by the inverse transpose), wound for a mirror."""
        tris = done["triangles"]
        if self._mirrors(st):
            tris = tris[:, [0, 2, 1]]
        positions = math3d.transform_points(st.matrix, done["positions"])
        normals = math3d.transform_normals(st.matrix, done["normals"])
        keep = slice(None)
        ok = _coords_ok(positions) & np.isfinite(normals).all(axis=1)
        if not ok.all():                  # scaled past the device's range: as in world space
            tri_ok = ok[tris].all(axis=1)
            self._warn_coords(_At(self.records[chunk][0]), int((~tri_ok).sum()))
            keep = np.flatnonzero(tri_ok)
            tris = tris[keep]
            positions = np.where(ok[:, None], positions, 0.0)
            normals = np.where(ok[:, None], normals, 0.0)
        t = len(tris)
        return dict(positions=positions, normals=normals,
                    vertex_material=done["vertex_material"], uv=done["uv"], triangles=tris,
                    v_chunk=np.full(len(positions), chunk), tri_chunk=np.full(t, chunk),
                    tri_material=done["tri_material"][keep],
                    tri_texture=done["tri_texture"][keep],
                    tri_mask=np.full(t, self._light_mask(st), np.uint64),
                    tri_cull=done["tri_cull"][keep])

    def _finish(self, blocks, textured):
        """Vertices shared and normals generated for ``blocks``: the arrays of a Scene, with
        each vertex's and triangle's chunk (v_chunk, tri_chunk)."""
        fields = ("tri_chunk", "corner_material", "tri_material", "tri_texture", "tri_mask",
                  "tri_cull", "tri_crease")
        if len(blocks) == 1:
            # one block (a big mesh, typically): its arrays as they are, without joined
            # copies; its faces increase, which is all the crease analysis needs of them
            b = blocks[0]
            positions, pos_chunk, tris, faces = b.positions, b.pos_chunk, b.tris, b.faces
            cat = {k: getattr(b, k) for k in fields}
            given = b.given_mask()
        else:
            # one set of arrays, triangles in chunk order
            pos_off = np.cumsum([0] + [len(b.positions) for b in blocks])
            face_off = np.cumsum([0] + [int(b.faces.max()) + 1 if len(b.faces) else 0
                                        for b in blocks])
            positions = np.concatenate([b.positions for b in blocks])
            pos_chunk = np.concatenate([b.pos_chunk for b in blocks])
            tris = np.concatenate([b.tris + o for b, o in zip(blocks, pos_off)])
            cat = {k: np.concatenate([getattr(b, k) for b in blocks]) for k in fields}
            faces = np.concatenate([b.faces + o for b, o in zip(blocks, face_off)])
            given = np.concatenate([b.given_mask() for b in blocks])
        tri_chunk = cat["tri_chunk"]
        order = None
        if (tri_chunk[1:] < tri_chunk[:-1]).any():
            order = stable_order(tri_chunk)
            tris, faces, given = tris[order], faces[order], given[order]
            cat = {k: v[order] for k, v in cat.items()}
            tri_chunk = cat["tri_chunk"]
        corner_mat, tri_mat = cat["corner_material"], cat["tri_material"]
        if len(blocks) > 1 or order is not None:
            # each face's triangles are adjacent: number them 0, 1, ... in order
            faces = np.r_[0, np.cumsum(np.diff(faces) != 0)] if len(faces) else faces
        # tri_chunk is sorted: each chunk's triangles are a run, found by its steps
        if tri_chunk[0] == tri_chunk[-1]:
            chunk_start = None
        else:
            chunk_start = np.flatnonzero(np.r_[True, tri_chunk[1:] != tri_chunk[:-1]])

        def per_chunk_all(flags):
            if chunk_start is None:
                return np.array([flags.all()])
            return np.logical_and.reduceat(flags, chunk_start)

        # generated normals: crease analysis of every such shape at once
        every = slice(None)
        gen = every if not given.any() else np.flatnonzero(~given)     # a slice: no copies
        n_gen = len(tris) if gen is every else len(gen)
        smooth_tri = np.zeros(len(tris), bool)
        mean = corner_normals = None
        if n_gen:
            g_tris, crease = tris[gen], cat["tri_crease"][gen]
            if (crease == crease[0]).all():
                crease = float(crease[0])
            mean, creased, corner_normals = crease_vertices(positions, g_tris, crease,
                                                            faces[gen])
            flags = np.ones(len(tris), bool)
            flags[gen] = ~(creased[g_tris[:, 0]] | creased[g_tris[:, 1]]
                           | creased[g_tris[:, 2]])
            ok = per_chunk_all(flags) & per_chunk_all(~given)
            if not textured and ok.any():
                # smooth-mesh shortcut: one normal and one material per position means the
                # vertices are the used positions themselves, no corner dedupe needed
                ok &= per_chunk_all((corner_mat[:, 1] == corner_mat[:, 0])
                                    & (corner_mat[:, 2] == corner_mat[:, 0]))
                g_mat = tri_mat[gen]
                if (g_mat == g_mat[0]).all():
                    # one material: each used position has it, and the corners of the
                    # chunks still ok have it (their corners agree with their triangle's)
                    vmat = np.full(len(positions), g_mat[0], np.int64)
                else:
                    vmat = np.zeros(len(positions), np.int64)
                    vmat[g_tris.reshape(-1)] = np.repeat(g_mat, 3)
                    flags = np.ones(len(tris), bool)
                    flags[gen] = (vmat[g_tris] == corner_mat[gen]).all(axis=1)
                    ok &= per_chunk_all(flags)
                smooth_tri = (np.full(len(tris), ok[0]) if chunk_start is None
                              else np.repeat(ok, np.diff(np.r_[chunk_start, len(tris)])))
        dedupe = np.flatnonzero(~smooth_tri)
        smooth = np.flatnonzero(smooth_tri)

        v_pos, v_nrm, v_mat, v_chunk, v_uv = [], [], [], [], []
        all_dedupe = len(dedupe) == len(tris)       # (then no copies of the whole arrays)
        out_tris = None if len(smooth) == len(tris) or all_dedupe else \
            np.empty((len(tris), 3), np.int64)
        n_s = 0
        if len(smooth):
            if len(smooth) == len(tris):
                smooth = every
            t_s = tris[smooth]
            used = np.zeros(len(positions), bool)
            used[t_s.reshape(-1)] = True
            if used.all():                  # the positions are the vertices, in order
                v_pos.append(positions)
                v_nrm.append(mean)
                v_mat.append(vmat)
                v_chunk.append(pos_chunk)
                remapped = t_s
            else:
                remap = np.cumsum(used) - 1
                v_pos.append(positions[used])
                v_nrm.append(mean[used])
                v_mat.append(vmat[used])
                v_chunk.append(pos_chunk[used])
                remapped = remap[t_s]
            if smooth is every:
                out_tris = remapped
            else:
                out_tris[smooth] = remapped
            n_s = int(used.sum())
        if len(dedupe):
            t_d = tris if all_dedupe else tris[dedupe]
            is_given = given[dedupe]
            # a vertex per distinct (position, normal, material, texture coordinate)
            corner_pos = t_d.reshape(-1)
            others = [(corner_mat if all_dedupe else corner_mat[dedupe]).reshape(-1)]
            if textured:
                uv_all = np.concatenate([b.uv if b.uv is not None else
                                         np.zeros((len(b.tris), 3, 2)) for b in blocks])
                uv_sel = uv_all[dedupe if order is None else order[dedupe]]
                others.append(uv_sel.reshape(-1, 2) + 0.0)
            if not is_given.any():
                # generated normals only: the crease analysis numbers each corner's
                # (position, normal), so the normals of the vertices alone are made
                rep, normals_of = corner_normals(
                    None if gen is every and all_dedupe else
                    dedupe if gen is every else np.searchsorted(gen, dedupe), vertices=True)
                first, inverse = _first_seen_by_rep(rep, others)
                nrm = normals_of(first)
                v_nrm.append(np.add(nrm, 0.0, out=nrm))              # -0.0 -> 0.0
                del rep, normals_of
            else:
                cn = np.empty((len(dedupe), 3, 3))
                rows = np.flatnonzero(is_given)
                src = dedupe[rows] if order is None else order[dedupe[rows]]
                cn[rows] = np.concatenate([b.normals if b.normals is not None else
                                           np.zeros((len(b.tris), 3, 3)) for b in blocks])[src]
                if not is_given.all():
                    rows = np.flatnonzero(~is_given)
                    # dedupe rows of generated normals, as positions in the gen list
                    gen_pos = dedupe[rows] if gen is every else np.searchsorted(gen,
                                                                                dedupe[rows])
                    cn[rows] = corner_normals(gen_pos)
                np.add(cn, 0.0, out=cn)                             # -0.0 -> 0.0
                first, inverse = _first_seen_corners(corner_pos, [cn.reshape(-1, 3)] + others)
                v_nrm.append(cn.reshape(-1, 3)[first])
            # the crease analysis' arrays freed before the vertices' are made
            mean = corner_normals = None
            src = corner_pos[first].astype(np.int64, copy=False)
            v_pos.append(np.take(positions, src, axis=0))
            v_mat.append(others[0][first].astype(np.int64, copy=False))
            v_chunk.append(pos_chunk[src])
            if textured:
                v_uv.append(others[1][first])
            if all_dedupe:
                out_tris = inverse.reshape(-1, 3).astype(np.int64, copy=False)
            else:
                out_tris[dedupe] = inverse.reshape(-1, 3) + n_s
        v_chunk = _join(v_chunk)
        pos_out, nrm_out, mat_out = (_join(v) for v in (v_pos, v_nrm, v_mat))
        uv_out = _join(v_uv) if textured else None
        perm = None
        if (smooth is every or len(smooth)) and len(dedupe) or \
                (v_chunk[1:] < v_chunk[:-1]).any():
            perm = stable_order(v_chunk)
            new_index = np.empty_like(perm)
            new_index[perm] = np.arange(len(perm))
            pos_out, nrm_out, mat_out = pos_out[perm], nrm_out[perm], mat_out[perm]
            uv_out = uv_out[perm] if textured else None
            out_tris = new_index[out_tris]
        return dict(positions=pos_out, normals=nrm_out, vertex_material=mat_out, uv=uv_out,
                    triangles=out_tris, v_chunk=v_chunk[perm] if perm is not None else v_chunk,
                    tri_chunk=tri_chunk, tri_material=tri_mat, tri_texture=cat["tri_texture"],
                    tri_mask=cat["tri_mask"], tri_cull=cat["tri_cull"])


def _rows_joined(arrays, rows, n_rows, dtype, width=1):
    """(joined, at, counts) of the ``arrays`` of the shapes ``rows`` of a batch of
    ``n_rows``: their entries joined (as rows of ``width``), where each shape's start and
    how many each holds (0 for the shapes not in ``rows``)."""
    counts = np.zeros(n_rows, np.int64)
    counts[rows] = np.fromiter(map(len, arrays), np.int64, len(rows))
    joined = _joined(arrays, dtype, width * int(counts.sum()))
    return joined if width == 1 else joined.reshape(-1, width), np.cumsum(counts) - counts, \
        counts


def _rows_index(nodes, name, rows, n_rows):
    """_rows_joined of the index lists field ``name`` of the shapes ``rows`` (``nodes``) as
    int64, and (n_rows,) whether each gives one (see index_given)."""
    indices = list(map(dict.get, map(_FIELDS, nodes), itertools.repeat(name),
                       itertools.repeat(_NO_INDEX)))
    if set(map(type, indices)) != {np.ndarray} or \
            set(map(_DTYPE_NDIM, indices)) != {(_INT64, 1)}:
        indices = [np.asarray(ni, np.int64).reshape(-1) for ni in indices]
    joined, at, counts = _rows_joined(indices, rows, n_rows, _INT64)
    firsts = np.r_[joined, 0][np.where(counts > 0, at, len(joined))]
    return joined, at, counts, index_given(counts, firsts)


def _vertex_indices(ci, tri_c, n_points):
    """(T, 3) ``ci[tri_c]``: int32 (the Scene's type, half the memory of int64) when the
    points allow it, gathered a slice at a time so that no int64 copy is made."""
    if n_points >= 2**31:
        return ci[tri_c]
    out = np.empty(tri_c.shape, np.int32)
    for a in range(0, len(tri_c), _ROWS_PER_SLICE):
        out[a:a + _ROWS_PER_SLICE] = np.take(ci, tri_c[a:a + _ROWS_PER_SLICE])
    return out


def _per_triangle(values, dtype, tri_rec):
    """(T,) ``values[tri_rec]`` as ``dtype``: one per shape of a batch, given per triangle
    (``tri_rec``, each triangle's shape); a read-only view of one value when all agree."""
    values = np.asarray(values, dtype)
    if len(values) and (values == values[0]).all():
        return np.broadcast_to(values[0], (len(tri_rec),))
    return values[tri_rec]


def _join(parts):
    """np.concatenate of ``parts``; the one part itself, without a copy, when alone."""
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _points(value, width, default_rows):
    """A field's (N, width) float64 array: the field's own array where it already is one,
    so that every use of a node sees the same array object (the instancing key)."""
    if value is None:
        return np.zeros((default_rows, width))
    if isinstance(value, np.ndarray) and value.ndim == 2 and value.shape[1] == width \
            and (value.dtype is _FLOAT64 or value.dtype == np.float64):
        return value
    return np.asarray(value, np.float64).reshape(-1, width)


#: the largest normal component the device's float32 arithmetic normalises (its square
#: must stay finite); given normals (1e308 0 1) and normals under a scale near zero go past it
MAX_NORMAL_COMPONENT = 1e18


def _device_normals(normals):
    """``normals`` with every row of a component past MAX_NORMAL_COMPONENT divided by its
    largest magnitude (the same direction, one a float32 device can normalise); the others
    as they are, bit for bit.  Checked by one reduction; a copy only where rows change."""
    if not len(normals) or np.abs(normals).max() <= MAX_NORMAL_COMPONENT:
        return normals
    size = np.abs(normals).max(axis=1)
    rows = size > MAX_NORMAL_COMPONENT
    normals = normals.copy()
    normals[rows] /= size[rows, None]
    return normals


def _similarity(matrix):
    """True when the linear part of ``matrix`` is a rotation (or mirror) times a uniform
    scale: A^T A = s^2 I, to rounding."""
    a = matrix[:3, :3]
    if not np.isfinite(a).all():
        return False
    g = a.T @ a
    s2 = np.trace(g) / 3
    return bool(s2 > 0 and np.abs(g - s2 * np.eye(3)).max() <= 1e-9 * s2)


_KNOWN_ORDERINGS = ("CLOCKWISE", "COUNTERCLOCKWISE")
_MATERIAL_NODE = operator.attrgetter("material")


#: the parts that close a Cone or Cylinder (VRML 1.0 ``parts``; ALL stands for them all)
_ALL_PARTS = {"Cone": frozenset(("SIDES", "BOTTOM")),
              "Cylinder": frozenset(("SIDES", "TOP", "BOTTOM"))}


def _primitive_solid(key):
    """True when a primitive of ``key`` (kind, sizes, parts) is closed, so back faces may be
    culled: a Cube, a Sphere, a Cone or Cylinder with all its parts; one with only some
    parts is seen through its open side."""
    kind, _, parts = key
    closes = _ALL_PARTS.get(kind)
    return closes is None or "ALL" in parts or closes <= set(parts)


def _lod_ranges(node):
    """An LOD's ``range`` as a tuple of floats, or None when a value is not finite or the
    ranges decrease."""
    ranges = np.asarray(node.fields.get("range", ()), np.float64).reshape(-1)
    if not np.isfinite(ranges).all() or (np.diff(ranges) < 0).any():
        return None
    return tuple(float(r) for r in ranges)


def _lod_levels_built(node):
    """How many children of an LOD node are built: one per level its ranges give (n
    ranges: n + 1 levels), at most one per child; the first child alone without a usable
    range."""
    ranges = _lod_ranges(node)
    if not ranges:
        return min(len(node.children), 1)
    return min(len(node.children), len(ranges) + 1)


def _culls(st):
    """Back faces of a face set may be culled: a solid shape of known vertex ordering."""
    return st.vertex_ordering in _KNOWN_ORDERINGS and st.shape_type == "SOLID"


def _unique_rows(key):
    """(unique rows, inverse) of a float64 matrix, by exact bit pattern, in first-seen order.

    Rows are hashed to 64 bits and the hashes made unique (one sort of integers instead of
    one of wide rows); every row is then compared with its group's representative, and any
    hash collision falls back to sorting the rows themselves."""
    key = key + 0.0                                   # -0.0 -> 0.0
    bits = np.ascontiguousarray(key).view(np.uint64)
    first, inverse = _first_seen(_row_hash([bits[:, j] for j in range(bits.shape[1])]))
    if not np.array_equal(bits, bits[first[inverse]]):          # a collision: exact path
        view = np.ascontiguousarray(key).view(
            np.dtype((np.void, key.dtype.itemsize * key.shape[1]))).reshape(-1)
        first, inverse = _first_seen(view)
    return key[first], inverse


def _row_hash(columns):
    """(n,) uint64 hash of rows given as (n,) uint64 columns."""
    h = np.zeros(len(columns[0]), np.uint64)
    with np.errstate(over="ignore"):
        for c in columns:
            h = (h ^ c) * np.uint64(0x9E3779B97F4A7C15)
            h ^= h >> np.uint64(29)
    return h


#: rounds of :func:`_first_seen_grouped` before the entries left are sorted
GROUP_ROUNDS = 4


def _first_seen_corners(positions, columns):
    """(first, inverse) as :func:`_first_seen` gives them of the corners (position index,
    then the float64 or int64 ``columns``: (n,) or (n, k) each), by exact bits: the
    distinct corners, numbered in first-seen order.  The values are hashed to 64 bits and
    grouped by position (see :func:`_first_seen_grouped`: no sort for the few vertices of
    a position); every corner is then compared with its representative, and any hash
    collision falls back to sorting the corners themselves."""
    n = len(positions)
    if not n:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    bits = [np.ascontiguousarray(c).view(np.uint64).reshape(n, -1) for c in columns]
    h = _row_hash([b[:, j] for b in bits for j in range(b.shape[1])])
    first, inverse, rep = _first_seen_grouped(h, positions)
    joined = np.flatnonzero(rep != np.arange(n))             # corners not first of theirs
    to = rep[joined]
    if not all(np.array_equal(b[joined], b[to]) for b in bits) or \
            not np.array_equal(positions[joined], positions[to]):  # a collision: exact path
        key = np.hstack([np.asarray(positions, np.float64).reshape(n, 1)]
                        + [b.view(np.float64) for b in bits])
        first, inverse = _first_seen(key.view(np.dtype((np.void, 8 * key.shape[1])))
                                     .reshape(-1))
    return first, inverse


def _first_seen_by_rep(rep, columns):
    """(first, inverse) as :func:`_first_seen_corners` gives them, of corners given by
    ``rep`` (each corner's first corner with the same position and normal) and the int64
    or float64 ``columns`` ((n,) or (n, k) each), by exact bits.  Where every corner's
    columns are those of its first corner (one material and texture coordinate per
    vertex, as most shapes have them) those first corners are the vertices; else the
    columns are hashed, grouped by ``rep``."""
    n = len(rep)
    if not n:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    is_first = rep == np.arange(n)
    joined = np.flatnonzero(~is_first)                      # corners of an earlier vertex
    to = rep[joined]
    for c in columns:
        bits = np.ascontiguousarray(c).view(np.uint64).reshape(n, -1)
        if not np.array_equal(bits[joined], bits[to]):
            return _first_seen_corners(rep, columns)
    del joined, to
    return _numbered_by_rep(rep, is_first)


def _numbered_by_rep(rep, is_first=None):
    """(first, inverse) as :func:`_first_seen` gives them, of entries given by ``rep``
    (each entry's first equal entry; ``is_first``: ``rep == arange``, when known): the
    representatives in index order are the first-seen order."""
    if is_first is None:
        is_first = rep == np.arange(len(rep))
    rank = np.cumsum(is_first) - 1              # a representative's number
    return np.flatnonzero(is_first), rank[rep]


def _first_seen_grouped(values, groups):
    """(first, inverse) as :func:`_first_seen` gives them, and each entry's first equal
    entry, of ``values`` whose entries in different ``groups`` (ints from 0) count as
    different.  Each round takes the first entry left in each group, and the entries left
    in its group equal to it join it; an entry that joins none has a value its group has
    not shown yet (a round takes every entry of each value it meets), so after
    GROUP_ROUNDS rounds -- enough for the few distinct vertices of a position -- the
    entries left are numbered by one sort of their (value, group) hashes.  Each entry's
    representative is then its value's first entry, and the representatives in index
    order are the first-seen order."""
    n = len(values)
    rep = np.empty(n, np.intp)                  # each entry's first equal entry
    left = np.arange(n)
    first_of = np.empty(int(groups.max()) + 1, np.intp)
    for _ in range(GROUP_ROUNDS):
        g = groups[left]
        first_of[g] = n
        np.minimum.at(first_of, g, left)        # the first entry left of each group
        cand = first_of[g]
        same = values[left] == values[cand]
        rep[left[same]] = cand[same]
        left = left[~same]
        if not len(left):
            break
    if len(left):                               # values not met in the rounds
        sub_first, sub_inverse = _first_seen(_row_hash([values[left],
                                                        groups[left].astype(np.uint64)]))
        rep[left] = left[sub_first[sub_inverse]]
    return _numbered_by_rep(rep) + (rep,)


def _first_seen(values):
    """(first, inverse) of the distinct entries of ``values`` in the order they first
    appear: ``first[g]`` is where the g-th distinct entry first appears, ``inverse[i]`` the
    g of entry i.  One unstable sort (several times faster than a stable one); the first
    index of each run of equal entries is then its smallest, found by a reduction."""
    n = len(values)
    if n == 0:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    order = np.argsort(values)
    ordered = values[order]
    new = np.empty(n, bool)
    new[0] = True
    new[1:] = ordered[1:] != ordered[:-1]
    runs = np.flatnonzero(new)
    run_first = np.minimum.reduceat(order, runs)            # runs in sorted order
    by_first = np.argsort(run_first)                         # distinct: any sort is stable
    rank = np.empty(len(runs), np.intp)
    rank[by_first] = np.arange(len(runs))
    inverse = np.empty(n, np.intp)
    inverse[order] = rank[np.cumsum(new) - 1]
    return run_first[by_first], inverse


def _default_uv(corners, starts):
    """The spec's default texture coordinates of the (T, 3, 3) corner points ``corners`` of
    shapes whose triangles start at ``starts``: per shape, S along the longest side of the
    bounding box of the points its triangles use, from 0 to 1, T along the second longest
    from 0 to its length / longest."""
    lo = np.minimum.reduceat(corners.min(axis=1), starts)
    hi = np.maximum.reduceat(corners.max(axis=1), starts)
    size = hi - lo
    order = np.argsort(-size, axis=1, kind="stable")
    shape = np.arange(len(starts))
    longest = size[shape, order[:, 0]]
    longest = np.where(longest > 0, longest, 1.0)
    of = np.repeat(shape, np.diff(np.r_[starts, len(corners)]))        # each triangle's
    tri = np.arange(len(corners))
    uv = np.empty(corners.shape[:2] + (2,))
    for k in range(2):                       # S, then T
        ax = order[of, k]
        uv[:, :, k] = (corners[tri, :, ax] - lo[of, ax][:, None]) / longest[of][:, None]
    return uv
