"""VRML 1.0 semantics: traverse the node tree with the spec's state and flatten it into a
:class:`Scene` of world-space triangles.

State slots (Coordinate3, Normal, TextureCoordinate2, Material, bindings, ShapeHints,
Texture2) are replaced by each node of their kind; the transformation and texture matrices
and the active lights accumulate.  Separator (and WWWAnchor, WWWInline) saves and restores all
of it, lights included, so a light lights only what follows it inside its Separator.  The
traversal is iterative: deep files cannot overflow the stack."""
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import math3d
from ..limits import DEFAULT_LIMITS
from .files import FileRefused, is_url, resolve_reference
from .cameras import OrthographicCamera, PerspectiveCamera, axis_angle_from_matrix
from .model import DirectionalLight, Material, PointLight, Scene, SpotLight, Texture
from .normals import crease_normals
from .shapes import cone, cube, cylinder, sphere
from .textures import TextureLoadError, load_image, sfimage_to_rgba
from .triangulate import triangulate

MAX_SCOPED_LIGHTS = 32          # bits of Scene.triangle_lights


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

    def copy(self):
        return replace(self, matrix=self.matrix.copy(), tex_matrix=self.tex_matrix.copy())


@dataclass
class _Chunk:
    """One shape's triangles before vertices are shared."""
    positions: np.ndarray          # (P, 3) world
    tris: np.ndarray               # (T, 3) into positions, CCW = front
    corner_normals: np.ndarray     # (T, 3, 3) world, or None: generate with crease_angle
    corner_uv: np.ndarray          # (T, 3, 2) or None
    corner_material: np.ndarray    # (T, 3) scene material ids
    tri_material: np.ndarray       # (T,)
    texture: int
    light_mask: int
    cull: bool
    crease_angle: float
    faces: np.ndarray              # (T,) polygon number (normal generation counts it once)


def _pick(values, i, default):
    if values is None:
        return default
    if len(values) == 0:
        return default
    return values[min(int(i), len(values) - 1)]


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


class Builder:
    def __init__(self, log, load_inline, limits=DEFAULT_LIMITS):
        self.log = log
        self.limits = limits                  # clraster.limits.LoadLimits
        self.load_inline = load_inline        # path -> root Node (raises SceneError)
        self.chunks = []
        self.materials = []
        self._material_ids = {}
        self.lights, self.cameras = [], []
        self.textures = []
        self._texture_ids = {}

    # -- state nodes ---------------------------------------------------------------------
    def material_id(self, node, i):
        f = node.fields if node is not None else {}
        empty = [k for k in ("ambientColor", "diffuseColor", "specularColor")
                 if k in f and len(f[k]) == 0]
        unlit = len(empty) == 3                       # "pre-lit": emissive colour only
        zero = (0.0, 0.0, 0.0)
        m = Material(
            ambient=zero if unlit else tuple(_pick(f.get("ambientColor"), i, (0.2, 0.2, 0.2))),
            diffuse=zero if unlit else tuple(_pick(f.get("diffuseColor"), i, (0.8, 0.8, 0.8))),
            specular=zero if unlit else tuple(_pick(f.get("specularColor"), i, zero)),
            emissive=tuple(_pick(f.get("emissiveColor"), i, zero)),
            shininess=float(_pick(f.get("shininess"), i, 0.2)),
            transparency=float(_pick(f.get("transparency"), i, 0.0)))
        m = replace(m, ambient=tuple(map(float, m.ambient)), diffuse=tuple(map(float, m.diffuse)),
                    specular=tuple(map(float, m.specular)), emissive=tuple(map(float, m.emissive)))
        key = (m.ambient, m.diffuse, m.specular, m.emissive, m.shininess, m.transparency)
        if key not in self._material_ids:
            self._material_ids[key] = len(self.materials)
            self.materials.append(m)
            if m.transparency > 0:
                self.log.warn("transparency", f"{node.filename}:{node.line}: Material "
                              "transparency is drawn opaque")
        return self._material_ids[key]

    def material_count(self, node):
        if node is None:
            return 1
        return max([1] + [len(v) for k, v in node.fields.items() if k != "isA"
                          and hasattr(v, "__len__")])

    def texture(self, node):
        f = node.fields
        where = f"{node.filename}:{node.line}"
        filename = f.get("filename", "")
        image = f.get("image")
        wrap = (f.get("wrapS", "REPEAT"), f.get("wrapT", "REPEAT"))
        if filename:
            try:
                path = resolve_reference(node.filename, filename, self.limits)
            except FileRefused as exc:
                self.log.warn("texture-url" if is_url(filename) else ("texture", filename),
                              f"{where}: texture {exc}")
            else:
                key = (str(path), wrap)
                if key in self._texture_ids:
                    return self._texture_ids[key]
                try:
                    rgba, comps = load_image(path, self.limits)
                except TextureLoadError as exc:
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

    def _add_texture(self, key, tex):
        self.textures.append(tex)
        if key is not None:
            self._texture_ids[key] = len(self.textures) - 1
        return len(self.textures) - 1

    def camera(self, node, st):
        f = node.fields
        pos = math3d.transform_points(st.matrix, [f.get("position", (0, 0, 1))])[0]
        ori = f.get("orientation", np.array([0, 0, 1, 0.0]))
        rot = st.matrix[:3, :3] @ math3d.rotate_axis_angle(ori[:3], ori[3])[:3, :3]
        u, _, vt = np.linalg.svd(rot)          # drop any scale of the current transform
        r = u @ vt
        if np.linalg.det(r) < 0:
            r = u @ np.diag([1, 1, -1]) @ vt
        common = dict(position=tuple(pos), orientation=axis_angle_from_matrix(r),
                      focal_distance=float(f.get("focalDistance", 5.0)))
        if node.kind == "PerspectiveCamera":
            cam = PerspectiveCamera(height_angle=float(f.get("heightAngle", 0.785398)), **common)
        else:
            cam = OrthographicCamera(height=float(f.get("height", 2.0)), **common)
        self.cameras.append(cam)

    def light(self, node, st):
        f = node.fields
        common = dict(color=tuple(map(float, f.get("color", (1.0, 1.0, 1.0)))),
                      intensity=float(f.get("intensity", 1.0)), on=bool(f.get("on", True)))
        rot = st.matrix[:3, :3]
        if node.kind == "DirectionalLight":
            d = rot @ np.asarray(f.get("direction", (0, 0, -1.0)), float)
            li = DirectionalLight(direction=tuple(d), **common)
        else:
            loc = tuple(math3d.transform_points(st.matrix, [f.get("location", (0, 0, 1.0))])[0])
            if node.kind == "PointLight":
                li = PointLight(location=loc, **common)
            else:
                d = rot @ np.asarray(f.get("direction", (0, 0, -1.0)), float)
                li = SpotLight(location=loc, direction=tuple(d),
                               drop_off_rate=float(f.get("dropOffRate", 0.0)),
                               cut_off_angle=float(f.get("cutOffAngle", 0.785398)), **common)
        self.lights.append(li)
        st.lights = st.lights + (len(self.lights) - 1,)

    # -- shapes --------------------------------------------------------------------------
    def _light_mask(self, st):
        mask = 0
        for i in st.lights:
            if i < MAX_SCOPED_LIGHTS:
                mask |= 1 << i
        return mask

    def _uv_transform(self, st, uv):
        if uv is None or np.allclose(st.tex_matrix, np.eye(3)):
            return uv
        h = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1)
        return (h @ st.tex_matrix.T)[..., :2]

    def _add_chunk(self, st, world, tris, corner_normals, corner_uv, corner_mat, tri_mat,
                   cull, faces, where):
        finite = np.isfinite(world).all(axis=1)
        if not finite.all():
            ok = finite[tris].all(axis=1)
            self.log.warn("nonfinite", f"{where}: coordinates that are NaN or infinite; "
                          f"{int((~ok).sum())} triangles dropped")
            keep = np.flatnonzero(ok)
            tris, faces, tri_mat, corner_mat = tris[keep], faces[keep], tri_mat[keep], corner_mat[keep]
            corner_normals = None if corner_normals is None else corner_normals[keep]
            corner_uv = None if corner_uv is None else corner_uv[keep]
            world = np.where(finite[:, None], world, 0.0)
        if len(tris) == 0:
            return
        flip = (st.vertex_ordering == "CLOCKWISE") != (np.linalg.det(st.matrix[:3, :3]) < 0)
        if flip:
            perm = [0, 2, 1]
            tris = tris[:, perm]
            corner_mat = corner_mat[:, perm]
            corner_normals = None if corner_normals is None else corner_normals[:, perm]
            corner_uv = None if corner_uv is None else corner_uv[:, perm]
        if st.texture >= 0 and corner_uv is None:
            corner_uv = np.zeros(tris.shape + (2,))
        self.chunks.append(_Chunk(world, tris, corner_normals,
                                  self._uv_transform(st, corner_uv) if st.texture >= 0 else None,
                                  corner_mat, tri_mat, st.texture, self._light_mask(st), cull,
                                  st.crease_angle, faces))

    def face_set(self, node, st):
        where = f"{node.filename}:{node.line}"
        f = node.fields
        ci = np.asarray(f.get("coordIndex", np.array([0])), dtype=np.int64)
        coords = st.coords
        n_coords = len(coords)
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
        world = math3d.transform_points(st.matrix, coords)

        tri_c, faces, n_faces = triangulate(
            ci, world, warn=lambda message: self.log.warn(("triangulate", message.split(" ", 1)[1]),
                                                          f"{where}: {message}"))
        if len(tri_c) == 0:
            return
        tris = ci[tri_c]                               # coordinate indices

        # materials
        n_mat = self.material_count(st.material)
        binding = st.material_binding
        mi = np.asarray(f.get("materialIndex", np.array([-1])), np.int64)
        mi_default = len(mi) == 0 or (len(mi) == 1 and mi[0] < 0)
        if binding in ("PER_FACE", "PER_PART"):
            corner_m = np.repeat(faces[:, None], 3, axis=1)
        elif binding in ("PER_FACE_INDEXED", "PER_PART_INDEXED") and not mi_default:
            corner_m = np.repeat(mi[np.minimum(faces, len(mi) - 1)][:, None], 3, axis=1)
        elif binding == "PER_VERTEX":
            corner_m = tris
        elif binding == "PER_VERTEX_INDEXED" and not mi_default:
            corner_m = mi[np.minimum(tri_c, len(mi) - 1)]
        else:
            corner_m = np.zeros_like(tris)
        corner_m = np.clip(corner_m, 0, n_mat - 1)
        ids = {int(m): self.material_id(st.material, int(m)) for m in np.unique(corner_m)}
        lut = np.zeros(int(corner_m.max()) + 1, np.int64)
        for k, v in ids.items():
            lut[k] = v
        corner_mat = lut[corner_m]

        # normals: given (Normal + NormalBinding) or generated from the crease angle
        corner_n = None
        if st.normals is not None and len(st.normals):
            ni = np.asarray(f.get("normalIndex", np.array([-1])), np.int64)
            ni_default = len(ni) == 0 or (len(ni) == 1 and ni[0] < 0)
            nb = st.normal_binding
            if nb in ("DEFAULT", "PER_VERTEX_INDEXED"):
                sel = tris if ni_default else ni[np.minimum(tri_c, len(ni) - 1)]
            elif nb == "PER_VERTEX":
                sel = tris
            elif nb in ("PER_FACE", "PER_PART"):
                sel = np.repeat(faces[:, None], 3, axis=1)
            elif nb in ("PER_FACE_INDEXED", "PER_PART_INDEXED"):
                sel = np.repeat((faces if ni_default else ni[np.minimum(faces, len(ni) - 1)])
                                [:, None], 3, axis=1)
            else:                                   # OVERALL
                sel = np.zeros_like(tris)
            if sel.min() < 0 or sel.max() >= len(st.normals):
                self.log.warn("normalindex", f"{where}: normal index out of range "
                              f"(there are {len(st.normals)} normals); normals generated")
            else:
                corner_n = math3d.transform_normals(st.matrix, st.normals[sel.reshape(-1)]) \
                    .reshape(-1, 3, 3)

        # texture coordinates: given, or the spec's default from the bounding box
        corner_uv = None
        if st.texture >= 0:
            tci = np.asarray(f.get("textureCoordIndex", np.array([-1])), np.int64)
            tci_default = len(tci) == 0 or (len(tci) == 1 and tci[0] < 0)
            tc = st.tex_coords
            if tc is not None and len(tc):
                sel = tris if tci_default else tci[np.minimum(tri_c, len(tci) - 1)]
                sel = np.clip(sel, 0, len(tc) - 1)
                corner_uv = tc[sel]
            else:
                corner_uv = _default_uv(coords, tris)
        self._add_chunk(st, world, tris, corner_n, corner_uv, corner_mat, corner_mat[:, 0],
                        st.vertex_ordering in ("CLOCKWISE", "COUNTERCLOCKWISE")
                        and st.shape_type == "SOLID", faces, where)

    def primitive(self, node, st):
        f = node.fields
        k = node.kind
        if k == "Cube":
            mesh = cube(float(f.get("width", 2)), float(f.get("height", 2)),
                        float(f.get("depth", 2)))
        elif k == "Sphere":
            mesh = sphere(float(f.get("radius", 1)))
        elif k == "Cone":
            mesh = cone(float(f.get("bottomRadius", 1)), float(f.get("height", 2)),
                        tuple(f.get("parts", {"ALL"})))
        else:
            mesh = cylinder(float(f.get("radius", 1)), float(f.get("height", 2)),
                            tuple(f.get("parts", {"ALL"})))
        pos, nrm, uv, tris, part = mesh
        if len(tris) == 0:
            return
        world = math3d.transform_points(st.matrix, pos)
        wn = math3d.transform_normals(st.matrix, nrm)
        n_mat = self.material_count(st.material)
        per_part = st.material_binding in ("PER_PART", "PER_FACE", "PER_PART_INDEXED",
                                           "PER_FACE_INDEXED")
        m = np.clip(part, 0, n_mat - 1) if per_part else np.zeros_like(part)
        ids = {int(v): self.material_id(st.material, int(v)) for v in np.unique(m)}
        tri_mat = np.array([ids[int(v)] for v in m], np.int64)
        # primitives are solid and counter-clockwise whatever ShapeHints say
        prim_state = replace(st, vertex_ordering="COUNTERCLOCKWISE")
        self._add_chunk(prim_state, world, tris, wn[tris], uv[tris] if st.texture >= 0 else None,
                        np.repeat(tri_mat[:, None], 3, axis=1), tri_mat, True,
                        np.arange(len(tris)), f"{node.filename}:{node.line}")

    # -- traversal -----------------------------------------------------------------------
    def traverse(self, root):
        st = _State(np.eye(4), np.zeros((1, 3)), tex_matrix=np.eye(3))
        stack = [("node", root)]
        active_inlines = set()
        while stack:
            op, arg = stack.pop()
            if op == "restore":
                st = arg
                continue
            if op == "restore_matrix":
                st.matrix = arg
                continue
            if op == "end_inline":
                active_inlines.discard(arg)
                continue
            node = arg
            k, f = node.kind, node.fields
            if k in ("Separator", "WWWAnchor"):
                stack.append(("restore", st))
                st = st.copy()
                stack.extend(("node", c) for c in reversed(node.children))
            elif k == "Group":
                stack.extend(("node", c) for c in reversed(node.children))
            elif k == "TransformSeparator":
                stack.append(("restore_matrix", st.matrix.copy()))
                stack.extend(("node", c) for c in reversed(node.children))
            elif k == "Switch":
                which = int(f.get("whichChild", -1))
                kids = node.children if which == -3 else (
                    [node.children[which]] if 0 <= which < len(node.children) else [])
                stack.extend(("node", c) for c in reversed(kids))
            elif k == "LOD":
                if node.children:                  # the most detailed level
                    stack.append(("node", node.children[0]))
            elif k == "WWWInline":          # read as if it were a Separator here
                root, path = self.inline(node, active_inlines)
                if root is not None:
                    active_inlines.add(path)
                    stack.append(("restore", st))
                    st = st.copy()
                    stack.append(("end_inline", path))
                    stack.append(("node", root))
            elif k == "Material":
                st.material = node
            elif k == "MaterialBinding":
                st.material_binding = f.get("value", "OVERALL")
            elif k == "NormalBinding":
                st.normal_binding = f.get("value", "DEFAULT")
            elif k == "Normal":
                st.normals = np.asarray(f.get("vector", np.zeros((0, 3))), float).reshape(-1, 3)
            elif k == "Coordinate3":
                st.coords = np.asarray(f.get("point", np.zeros((1, 3))), float).reshape(-1, 3)
            elif k == "TextureCoordinate2":
                st.tex_coords = np.asarray(f.get("point", np.zeros((1, 2))), float).reshape(-1, 2)
            elif k == "Texture2":
                st.texture = self.texture(node)
            elif k == "Texture2Transform":
                st.tex_matrix = st.tex_matrix @ _texture_matrix(f)
            elif k == "ShapeHints":
                st.vertex_ordering = f.get("vertexOrdering", "UNKNOWN_ORDERING")
                st.shape_type = f.get("shapeType", "UNKNOWN_SHAPE_TYPE")
                st.crease_angle = float(f.get("creaseAngle", 0.5))
            elif k in ("Transform", "Translation", "Rotation", "Scale", "MatrixTransform"):
                st.matrix = st.matrix @ transform_matrix(node)
            elif k == "IndexedFaceSet":
                self.face_set(node, st)
            elif k in ("Cube", "Sphere", "Cone", "Cylinder"):
                self.primitive(node, st)
            elif k in ("PerspectiveCamera", "OrthographicCamera"):
                self.camera(node, st)
            elif k in ("DirectionalLight", "PointLight", "SpotLight"):
                self.light(node, st)
            elif k in ("IndexedLineSet", "PointSet", "AsciiText"):
                self.log.warn(("skipped", k), f"{node.filename}:{node.line}: {k} is not drawn "
                              "(clraster draws faces only)")

    def inline(self, node, active):
        """(root Node, resolved path) of a WWWInline's local file, or (None, None)."""
        name = node.fields.get("name", "")
        where = f"{node.filename}:{node.line}"
        if not name:
            return None, None
        try:
            path = str(resolve_reference(node.filename, name, self.limits))
        except FileRefused as exc:
            self.log.warn("inline-url" if is_url(name) else ("inline", name),
                          f"{where}: WWWInline {exc}")
            return None, None
        if path in active:
            self.log.warn(("inline-cycle", path), f"{where}: WWWInline {name} includes "
                          "itself; cycle cut")
            return None, None
        try:
            return self.load_inline(path), path
        except Exception as exc:   # a broken inline is a warning; the rest renders
            self.log.warn(("inline", path), f"{where}: WWWInline {name} skipped: {exc}")
            return None, None

    # -- the flattened scene -------------------------------------------------------------
    def scene(self, name):
        textured = any(c.texture >= 0 for c in self.chunks)
        scoped = len({c.light_mask for c in self.chunks}) > 1 or any(
            c.light_mask != (1 << min(len(self.lights), MAX_SCOPED_LIGHTS)) - 1
            for c in self.chunks)
        if len(self.lights) > MAX_SCOPED_LIGHTS and scoped:
            self.log.warn("lights", f"{len(self.lights)} lights: those past the "
                          f"{MAX_SCOPED_LIGHTS}th light every shape")
        pos_l, nrm_l, uv_l, vmat_l, tri_l, tmat_l, tex_l, mask_l, cull_l = ([] for _ in range(9))
        base = 0
        for c in self.chunks:
            t = len(c.tris)
            cn = c.corner_normals
            if cn is None and not textured and (c.corner_material == c.corner_material[:, :1]).all():
                # smooth-mesh shortcut: one normal and one material per position means the
                # vertices are the used positions themselves, no corner dedupe needed
                vn, cn = crease_normals(c.positions, c.tris, c.crease_angle, c.faces,
                                        per_vertex=True)
                vmat = np.zeros(len(c.positions), np.int64)
                vmat[c.tris.reshape(-1)] = np.repeat(c.tri_material, 3)
                pos_mat_ok = vn is not None and (vmat[c.tris] == c.corner_material).all()
                if pos_mat_ok:
                    used = np.zeros(len(c.positions), bool)
                    used[c.tris.reshape(-1)] = True
                    remap = np.cumsum(used) - 1
                    pos_l.append(c.positions[used])
                    nrm_l.append(vn[used])
                    vmat_l.append(vmat[used].astype(np.int32))
                    tri_l.append(remap[c.tris] + base)
                    tmat_l.append(c.tri_material)
                    tex_l.append(np.full(t, c.texture))
                    mask_l.append(np.full(t, c.light_mask, np.uint64))
                    cull_l.append(np.full(t, c.cull))
                    base += int(used.sum())
                    continue
                if vn is not None:      # smooth, but materials differ at some position:
                    cn = vn[c.tris]     # the corner normals are the vertex normals
            if cn is None:
                cn = crease_normals(c.positions, c.tris, c.crease_angle, c.faces)
            cols = [c.tris.reshape(-1, 1).astype(np.float64), cn.reshape(-1, 3),
                    c.corner_material.reshape(-1, 1).astype(np.float64)]
            if textured:
                cuv = c.corner_uv if c.corner_uv is not None else np.zeros((t, 3, 2))
                cols.append(cuv.reshape(-1, 2))
            key = np.ascontiguousarray(np.hstack(cols))
            uniq, inverse = _unique_rows(key)
            pos_l.append(c.positions[uniq[:, 0].astype(np.int64)])
            nrm_l.append(uniq[:, 1:4])
            vmat_l.append(uniq[:, 4].astype(np.int32))
            if textured:
                uv_l.append(uniq[:, 5:7])
            tri_l.append(inverse.reshape(-1, 3) + base)
            tmat_l.append(c.tri_material)
            tex_l.append(np.full(t, c.texture))
            mask_l.append(np.full(t, c.light_mask, np.uint64))
            cull_l.append(np.full(t, c.cull))
            base += len(uniq)
        warnings = self.log.messages()
        common = dict(materials=self.materials or [Material()], lights=self.lights,
                      cameras=self.cameras, warnings=warnings, name=name,
                      textures=self.textures)
        if not self.chunks:
            return Scene(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), np.int32), **common)
        return Scene(np.concatenate(pos_l), np.concatenate(nrm_l), np.concatenate(tri_l),
                     triangle_material=np.concatenate(tmat_l),
                     vertex_material=np.concatenate(vmat_l),
                     triangle_cull=np.concatenate(cull_l),
                     uv=np.concatenate(uv_l) if textured else None,
                     triangle_texture=np.concatenate(tex_l),
                     triangle_lights=(np.concatenate(mask_l).astype(np.uint32) if scoped
                                      else None),
                     **common)


def _unique_rows(key):
    """(unique rows, inverse) of a float64 matrix, by exact bit pattern, in first-seen order.

    Rows are hashed to 64 bits and the hashes made unique (one sort of integers instead of
    one of wide rows); every row is then compared with its group's representative, and any
    hash collision falls back to sorting the rows themselves."""
    key = key + 0.0                                   # -0.0 -> 0.0
    bits = np.ascontiguousarray(key).view(np.uint64)
    h = np.zeros(len(key), np.uint64)
    with np.errstate(over="ignore"):
        for j in range(bits.shape[1]):
            h = (h ^ bits[:, j]) * np.uint64(0x9E3779B97F4A7C15)
            h ^= h >> np.uint64(29)
    _, first, inverse = np.unique(h, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    if not np.array_equal(bits, bits[first[inverse]]):          # a collision: exact path
        view = np.ascontiguousarray(key).view(
            np.dtype((np.void, key.dtype.itemsize * key.shape[1]))).reshape(-1)
        _, first, inverse = np.unique(view, return_index=True, return_inverse=True)
        inverse = inverse.reshape(-1)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return key[first[order]], rank[inverse]


def _default_uv(coords, tris):
    """The spec's default texture coordinates: S along the longest side of the shape's
    bounding box from 0 to 1, T along the second longest from 0 to its length / longest."""
    used = coords[np.unique(tris)]
    lo, hi = used.min(axis=0), used.max(axis=0)
    size = hi - lo
    order = np.argsort(-size, kind="stable")
    s_ax, t_ax = order[0], order[1]
    longest = size[s_ax] if size[s_ax] > 0 else 1.0
    p = coords[tris]
    return np.stack([(p[..., s_ax] - lo[s_ax]) / longest, (p[..., t_ax] - lo[t_ax]) / longest], -1)
