"""The flattened scene: world-space triangles with materials, lights and cameras.

Built by a loader (VRML) or by hand; knows nothing of OpenCL.  Every triangle is wound
counter-clockwise seen from its front (loaders flip CLOCKWISE shapes)."""
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import SceneError
from .transparency import texture_alpha_kind
from .lod import check_lods


@dataclass
class Material:
    ambient: tuple = (0.2, 0.2, 0.2)
    diffuse: tuple = (0.8, 0.8, 0.8)
    specular: tuple = (0.0, 0.0, 0.0)
    emissive: tuple = (0.0, 0.0, 0.0)
    shininess: float = 0.2          # specular exponent m = 128 * shininess (clamped to [0,1])
    transparency: float = 0.0

    @property
    def exponent(self):
        return 128.0 * min(max(float(self.shininess), 0.0), 1.0)


@dataclass
class DirectionalLight:
    direction: tuple = (0.0, 0.0, -1.0)    # world space, the way the light travels
    color: tuple = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    on: bool = True


@dataclass
class PointLight:
    location: tuple = (0.0, 0.0, 1.0)      # world space
    color: tuple = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    on: bool = True


@dataclass
class SpotLight:
    location: tuple = (0.0, 0.0, 1.0)      # world space
    direction: tuple = (0.0, 0.0, -1.0)    # world space, the way the light travels
    color: tuple = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    on: bool = True
    drop_off_rate: float = 0.0             # spot exponent 128 * drop_off_rate
    cut_off_angle: float = 0.785398        # half angle of the cone, radians


@dataclass(eq=False)
class Texture:
    """An RGBA8 image, row 0 at t = 0 (the bottom, as VRML's SFImage), and its wrap modes."""
    image: np.ndarray                      # (H, W, 4) uint8
    wrap_s: str = "REPEAT"                 # REPEAT | CLAMP
    wrap_t: str = "REPEAT"
    components: int = 3                    # 1, 2: intensity (modulates); 3, 4: colour
    name: str = ""

    @property
    def alpha_kind(self):
        """How the texture's alpha draws, decided from its content
        (:func:`clraster.scene.transparency.texture_alpha_kind`): "opaque", "cutout"
        (alpha 0 or 255 but for a few texels: an alpha test in the opaque pass) or "blend"
        (blended in depth order).  Worked out once per image array."""
        cached = self.__dict__.get("_alpha_kind_cache")
        if cached is not None and cached[0] is self.image:
            return cached[1]
        kind = texture_alpha_kind(self.image, self.components)
        self.__dict__["_alpha_kind_cache"] = (self.image, kind)
        return kind


#: the Scene fields that hold arrays (read-only once assigned)
ARRAY_FIELDS = frozenset(("positions", "normals", "triangles", "triangle_material",
                          "vertex_material", "triangle_cull", "uv", "triangle_texture",
                          "triangle_lights", "lines", "line_material", "line_lit",
                          "line_lights", "points", "point_material", "point_lit",
                          "point_lights", "triangle_branch", "line_branch",
                          "point_branch"))


@dataclass(eq=False)
class Scene:
    """Triangles in world space.

    positions (V, 3) float64, normals (V, 3) float (need not be unit), vertex_material (V,)
    int32, triangles (T, 3) int32 vertex indices (CCW = front), triangle_material (T,) int32,
    triangle_cull (T,) bool (solid shape with known ordering: back faces may be culled),
    materials, lights, cameras (the first is used), warnings from the loader.
    Optional: uv (V, 2) texture coordinates, triangle_texture (T,) int32 index into textures
    or -1, triangle_lights (T,) uint32 bit mask of the lights (bit i: scene.lights[i]) that
    reach the triangle (None: every light reaches every triangle; at most 32 lights then).
    Lines and points share the vertices: lines (L, 2) int32 vertex indices (1 px wide
    segments), line_material (L,) int32, line_lit (L,) bool (True: lit with the vertex
    normals; False, the default: drawn in the material's diffuse colour, unlit, as VRML 1.0
    draws lines without normals), line_lights (L,) uint32 masks as triangle_lights; points
    (P,) int32 vertex indices (one pixel each), point_material, point_lit, point_lights
    likewise.  The renderer draws them after the triangles, depth-tested against them.
    LOD: lods, a list of :class:`clraster.scene.lod.Lod` records, and triangle_branch (T,)
    int32, the LOD branch of each triangle (-1: under no LOD), line_branch (L,) and
    point_branch (P,) likewise; a view draws the primitives of the branches
    :func:`clraster.scene.lod.select_levels` picks, and the untagged ones.

    The arrays are read-only (``flags.writeable`` is False; arrays assigned later are made
    read-only too): renderers cache a scene's bounds and device buffers per Scene object.
    A Scene holds read-only views of arrays given to it without a copy; change such an
    array through your own reference only before the Scene is built."""
    positions: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray
    triangle_material: np.ndarray = None
    vertex_material: np.ndarray = None
    triangle_cull: np.ndarray = None
    materials: list = field(default_factory=lambda: [Material()])
    lights: list = field(default_factory=list)
    cameras: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    name: str = ""
    uv: np.ndarray = None
    triangle_texture: np.ndarray = None
    textures: list = field(default_factory=list)
    triangle_lights: np.ndarray = None
    lines: np.ndarray = None
    line_material: np.ndarray = None
    line_lit: np.ndarray = None
    line_lights: np.ndarray = None
    points: np.ndarray = None
    point_material: np.ndarray = None
    point_lit: np.ndarray = None
    point_lights: np.ndarray = None
    triangle_branch: np.ndarray = None
    lods: list = field(default_factory=list)
    line_branch: np.ndarray = None
    point_branch: np.ndarray = None

    def __post_init__(self):
        self.positions = np.ascontiguousarray(self.positions, dtype=np.float64).reshape(-1, 3)
        self.normals = np.ascontiguousarray(self.normals, dtype=np.float64).reshape(-1, 3)
        self.triangles = np.ascontiguousarray(self.triangles, dtype=np.int32).reshape(-1, 3)
        n_v, n_t = len(self.positions), len(self.triangles)
        if len(self.normals) != n_v:
            raise SceneError(f"{len(self.normals)} normals for {n_v} vertices")
        if n_t and (self.triangles.min() < 0 or self.triangles.max() >= n_v):
            raise SceneError(f"triangle vertex index out of range 0..{n_v - 1}")
        if self.triangle_material is None:
            self.triangle_material = np.zeros(n_t, np.int32)
        self.triangle_material = np.ascontiguousarray(self.triangle_material, np.int32)
        self._check_lines_points(n_v)
        #: True when vertex_material was given: the diffuse colour then varies per vertex
        self.per_vertex_material = self.vertex_material is not None
        if self.vertex_material is None:
            self._split_vertices_by_material()
            n_v = len(self.positions)
        if self.triangle_cull is None:
            self.triangle_cull = np.zeros(n_t, bool)
        self.triangle_material = np.ascontiguousarray(self.triangle_material, np.int32)
        self.vertex_material = np.ascontiguousarray(self.vertex_material, np.int32)
        self.triangle_cull = np.ascontiguousarray(self.triangle_cull, bool)
        if not self.materials:
            self.materials = [Material()]
        if self.uv is not None:
            self.uv = np.ascontiguousarray(self.uv, np.float64).reshape(-1, 2)
            if len(self.uv) != n_v:
                raise SceneError(f"{len(self.uv)} texture coordinates for {n_v} vertices")
        if self.triangle_texture is None:
            self.triangle_texture = np.full(n_t, -1, np.int32)
        self.triangle_texture = np.ascontiguousarray(self.triangle_texture, np.int32)
        if len(self.triangle_texture) != n_t or (
                n_t and self.triangle_texture.max() >= len(self.textures)):
            raise SceneError("triangle_texture: wrong length or index past the textures")
        if (self.triangle_texture >= 0).any() and self.uv is None:
            raise SceneError("textured triangles need uv coordinates")
        if self.triangle_lights is not None:
            self.triangle_lights = np.ascontiguousarray(self.triangle_lights, np.uint32)
            if len(self.triangle_lights) != n_t:
                raise SceneError("triangle_lights: one mask per triangle")
        for name, arr, n in (("triangle_material", self.triangle_material, n_t),
                             ("line_material", self.line_material, len(self.lines)),
                             ("point_material", self.point_material, len(self.points)),
                             ("vertex_material", self.vertex_material, n_v)):
            if len(arr) != n or (n and (arr.min() < 0 or arr.max() >= len(self.materials))):
                raise SceneError(f"{name}: wrong length or index past the {len(self.materials)}"
                                 " materials")
        self._check_lod_branches(n_t)

    def _check_lod_branches(self, n_t):
        """triangle_branch, line_branch, point_branch as int32 arrays, one per primitive (by
        default -1 everywhere: one broadcast value, no memory per primitive), checked
        against lods."""
        n_branches = 0
        for name, kind, n in (("triangle_branch", "triangle", n_t),
                              ("line_branch", "line", len(self.lines)),
                              ("point_branch", "point", len(self.points))):
            arr = getattr(self, name)
            if arr is None:
                arr = np.broadcast_to(np.int32(-1), (n,))
            else:
                arr = np.ascontiguousarray(arr, np.int32)
            if arr.shape != (n,) or (n and arr.min() < -1):
                raise SceneError(f"{name}: one LOD branch (or -1) per {kind}")
            setattr(self, name, arr)
            n_branches = max(n_branches, int(arr.max()) + 1 if n else 0)
        self.lods = list(self.lods)
        check_lods(self.lods, n_branches)

    def __setattr__(self, name, value):
        if name in ARRAY_FIELDS and isinstance(value, np.ndarray):
            value = value.view()
            value.flags.writeable = False
        object.__setattr__(self, name, value)

    def __setstate__(self, state):      # unpickled (worker processes): read-only again
        for name, value in state.items():
            setattr(self, name, value)

    def _check_lines_points(self, n_v):
        """lines, points and their per-primitive arrays: shapes, lengths and vertex indices
        checked, defaults filled in (material 0, unlit)."""
        self.lines = np.ascontiguousarray(
            np.zeros((0, 2)) if self.lines is None else self.lines, np.int32)
        self.points = np.ascontiguousarray(
            np.zeros(0) if self.points is None else self.points, np.int32)
        if self.lines.ndim != 2 or self.lines.shape[1] != 2 or self.points.ndim != 1:
            raise SceneError("lines: give (L, 2) vertex indices; points: (P,) vertex indices")
        for kind, idx in (("line", self.lines), ("point", self.points)):
            n = len(idx)
            if idx.size and (idx.min() < 0 or idx.max() >= n_v):
                raise SceneError(f"{kind} vertex index out of range 0..{n_v - 1}")
            mat = getattr(self, f"{kind}_material")
            lit = getattr(self, f"{kind}_lit")
            masks = getattr(self, f"{kind}_lights")
            mat = np.zeros(n, np.int32) if mat is None else np.ascontiguousarray(mat, np.int32)
            lit = np.zeros(n, bool) if lit is None else np.ascontiguousarray(lit, bool)
            if mat.shape != (n,) or lit.shape != (n,):
                raise SceneError(f"{kind}_material, {kind}_lit: one value per {kind}")
            if masks is not None:
                masks = np.ascontiguousarray(masks, np.uint32)
                if masks.shape != (n,):
                    raise SceneError(f"{kind}_lights: one mask per {kind}")
            setattr(self, f"{kind}_material", mat)
            setattr(self, f"{kind}_lit", lit)
            setattr(self, f"{kind}_lights", masks)

    def _split_vertices_by_material(self):
        """Give each vertex one material: vertices shared by primitives (triangles, lines,
        points) of different materials are duplicated (per-vertex lighting needs one
        material per vertex)."""
        n_t, n_l = len(self.triangles), len(self.lines)
        corner_v = np.concatenate([self.triangles.reshape(-1), self.lines.reshape(-1),
                                   self.points]).astype(np.int64)
        corner_m = np.concatenate([np.repeat(self.triangle_material.astype(np.int64), 3),
                                   np.repeat(self.line_material.astype(np.int64), 2),
                                   self.point_material.astype(np.int64)])
        vm = np.full(len(self.positions), -1, np.int64)
        vm[corner_v] = corner_m
        if len(corner_v) == 0 or (vm[corner_v] == corner_m).all():
            self.vertex_material = np.maximum(vm, 0).astype(np.int32)
            return
        key = corner_v * (int(corner_m.max()) + 1) + corner_m
        uniq, inverse = np.unique(key, return_inverse=True)
        src = uniq // (int(corner_m.max()) + 1)
        self.positions = self.positions[src]
        self.normals = self.normals[src]
        if self.uv is not None:
            self.uv = np.asarray(self.uv)[src]
        self.vertex_material = (uniq % (int(corner_m.max()) + 1)).astype(np.int32)
        inverse = inverse.reshape(-1).astype(np.int32)
        self.triangles = inverse[:3 * n_t].reshape(-1, 3)
        self.lines = inverse[3 * n_t:3 * n_t + 2 * n_l].reshape(-1, 2)
        self.points = inverse[3 * n_t + 2 * n_l:]

    @property
    def n_triangles(self):
        return len(self.triangles)

    @property
    def n_vertices(self):
        return len(self.positions)

    @property
    def n_lines(self):
        return len(self.lines)

    @property
    def n_points(self):
        return len(self.points)

    def bounds(self):
        """(min xyz, max xyz) of the vertices used by triangles, lines and points, float64;
        None if empty.  Computed once per positions and index arrays (they are read-only)."""
        cached = self.__dict__.get("_bounds_cache")
        key = (self.positions, self.triangles, self.lines, self.points)
        if cached is not None and all(a is b for a, b in zip(cached[0], key)):
            return cached[1]
        if self.n_triangles + self.n_lines + self.n_points == 0:
            result = None
        else:
            used = np.zeros(self.n_vertices, bool)
            used[self.triangles.reshape(-1)] = True
            used[self.lines.reshape(-1)] = True
            used[self.points] = True
            pts = self.positions[used]
            result = (pts.min(axis=0), pts.max(axis=0))
        self.__dict__["_bounds_cache"] = (key, result)
        return result

    @property
    def origin(self):
        """Centre of the bounds: device positions are stored relative to it (float32)."""
        b = self.bounds()
        return np.zeros(3) if b is None else (b[0] + b[1]) / 2.0

    def translated(self, offset):
        """A copy moved by ``offset`` (world units), lights and cameras too."""
        import copy
        off = np.asarray(offset, dtype=np.float64)
        out = copy.deepcopy(self)
        for name in ARRAY_FIELDS:          # deep copies are writeable: read-only again
            setattr(out, name, getattr(out, name))
        out.positions = self.positions + off
        for obj in out.lights + out.cameras:
            attr = "location" if isinstance(obj, (PointLight, SpotLight)) else "position"
            if hasattr(obj, attr):
                setattr(obj, attr, tuple(np.asarray(getattr(obj, attr), float) + off))
        out.lods = [replace(lod, center=tuple(np.asarray(lod.center, float) + off))
                    for lod in out.lods]
        return out
