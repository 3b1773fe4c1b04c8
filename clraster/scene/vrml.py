"""VRML 1.0 loader: text -> node tree -> flattened :class:`Scene`.

Covers the subset the course text uses and a little more (see README): Separator, Group,
TransformSeparator, Switch, Transform/Translation/Rotation/Scale/MatrixTransform, Material,
MaterialBinding, Coordinate3, IndexedFaceSet, ShapeHints, cameras, directional and point
lights, Info.  Unknown nodes and unknown fields are skipped with one warning per name."""
import gzip
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import math3d
from ..errors import SceneError
from .model import (DirectionalLight, Material, OrthographicCamera, PerspectiveCamera,
                    PointLight, Scene)
from .normals import crease_normals

# field type of every field of every known node
_NODE_FIELDS = {
    "Separator": {"renderCulling": "SFEnum"},
    "Group": {}, "TransformSeparator": {},
    "Switch": {"whichChild": "SFLong"},
    "Info": {"string": "SFString"},
    "Material": {"ambientColor": "MFColor", "diffuseColor": "MFColor",
                 "specularColor": "MFColor", "emissiveColor": "MFColor",
                 "shininess": "MFFloat", "transparency": "MFFloat"},
    "MaterialBinding": {"value": "SFEnum"},
    "NormalBinding": {"value": "SFEnum"},
    "Normal": {"vector": "MFVec3f"},
    "Coordinate3": {"point": "MFVec3f"},
    "IndexedFaceSet": {"coordIndex": "MFLong", "materialIndex": "MFLong",
                       "normalIndex": "MFLong", "textureCoordIndex": "MFLong"},
    "ShapeHints": {"vertexOrdering": "SFEnum", "shapeType": "SFEnum", "faceType": "SFEnum",
                   "creaseAngle": "SFFloat"},
    "PerspectiveCamera": {"position": "SFVec3f", "orientation": "SFRotation",
                          "focalDistance": "SFFloat", "heightAngle": "SFFloat"},
    "OrthographicCamera": {"position": "SFVec3f", "orientation": "SFRotation",
                           "focalDistance": "SFFloat", "height": "SFFloat"},
    "DirectionalLight": {"on": "SFBool", "intensity": "SFFloat", "color": "SFColor",
                         "direction": "SFVec3f"},
    "PointLight": {"on": "SFBool", "intensity": "SFFloat", "color": "SFColor",
                   "location": "SFVec3f"},
    "Transform": {"translation": "SFVec3f", "rotation": "SFRotation",
                  "scaleFactor": "SFVec3f", "scaleOrientation": "SFRotation",
                  "center": "SFVec3f"},
    "Translation": {"translation": "SFVec3f"},
    "Rotation": {"rotation": "SFRotation"},
    "Scale": {"scaleFactor": "SFVec3f"},
    "MatrixTransform": {"matrix": "SFMatrix"},
}
_GROUPS = {"Separator", "Group", "TransformSeparator", "Switch"}
_SF_COUNT = {"SFFloat": 1, "SFLong": 1, "SFVec2f": 2, "SFVec3f": 3, "SFColor": 3,
             "SFRotation": 4, "SFMatrix": 16}
_MF_WIDTH = {"MFFloat": 1, "MFLong": 1, "MFVec2f": 2, "MFVec3f": 3, "MFColor": 3}
_WORD = re.compile(r'[^\s,{}\[\]"#()|]+')
_SKIP = re.compile(r'(?:[\s,]+|#[^\n\r]*)*')


@dataclass
class Node:
    type: str
    fields: dict = field(default_factory=dict)
    children: list = field(default_factory=list)
    line: int = 0


class _Parser:
    def __init__(self, text, filename):
        self.text, self.filename, self.pos = text, filename, 0
        self.defs = {}
        self.warnings = []
        self._warned = set()

    # -- low level -----------------------------------------------------------------------
    def where(self, pos=None):
        pos = self.pos if pos is None else pos
        line = self.text.count("\n", 0, pos) + 1
        col = pos - (self.text.rfind("\n", 0, pos) + 1) + 1
        return f"{self.filename}:{line}:{col}"

    def error(self, msg, pos=None):
        raise SceneError(f"{self.where(pos)}: {msg}")

    def warn_once(self, key, msg):
        if key not in self._warned:
            self._warned.add(key)
            self.warnings.append(f"{self.where()}: {msg}")

    def skip(self):
        self.pos = _SKIP.match(self.text, self.pos).end()

    def peek(self):
        self.skip()
        return self.text[self.pos] if self.pos < len(self.text) else ""

    def word(self, what):
        self.skip()
        m = _WORD.match(self.text, self.pos)
        if not m:
            found = self.text[self.pos:self.pos + 10] or "end of file"
            self.error(f"expected {what}, found {found!r}")
        self.pos = m.end()
        return m.group(0)

    def expect(self, ch, what):
        if self.peek() != ch:
            found = self.text[self.pos:self.pos + 10] or "end of file"
            self.error(f"expected '{ch}' {what}, found {found!r}")
        self.pos += 1

    def number(self, what, integer=False):
        start = self.pos
        tok = self.word(what)
        try:
            return int(tok, 0) if integer else float(tok)
        except ValueError:
            try:
                return int(tok, 0) if not integer else int(float(tok))
            except ValueError:
                self.error(f"expected a number for {what}, found {tok!r}", start)

    def string(self, what):
        if self.peek() == '"':
            out, i = [], self.pos + 1
            while i < len(self.text):
                c = self.text[i]
                if c == "\\" and i + 1 < len(self.text):
                    out.append(self.text[i + 1])
                    i += 2
                    continue
                if c == '"':
                    self.pos = i + 1
                    return "".join(out)
                out.append(c)
                i += 1
            self.error(f"unterminated string in {what}")
        return self.word(what)

    # -- values --------------------------------------------------------------------------
    def value(self, ftype, what):
        if ftype in _SF_COUNT:
            vals = [self.number(what, ftype == "SFLong") for _ in range(_SF_COUNT[ftype])]
            return vals[0] if len(vals) == 1 else np.array(vals, dtype=np.float64)
        if ftype == "SFBool":
            tok = self.word(what)
            if tok in ("TRUE", "1"):
                return True
            if tok in ("FALSE", "0"):
                return False
            self.error(f"expected TRUE or FALSE for {what}, found {tok!r}")
        if ftype == "SFEnum":
            return self.word(what)
        if ftype == "SFString":
            return self.string(what)
        if ftype in _MF_WIDTH:
            return self.mf_numbers(ftype, what)
        self.error(f"no parser for field type {ftype}")

    def mf_numbers(self, ftype, what):
        width = _MF_WIDTH[ftype]
        integer = ftype == "MFLong"
        if self.peek() != "[":
            vals = [self.number(what, integer) for _ in range(width)]
            return np.array(vals, dtype=np.int64 if integer else np.float64).reshape(-1, width) \
                if width > 1 else np.array(vals, dtype=np.int64 if integer else np.float64)
        start = self.pos
        end = self.text.find("]", start)
        if end < 0:
            self.error(f"unterminated '[' in {what}", start)
        body = re.sub(r"#[^\n\r]*", " ", self.text[start + 1:end]).replace(",", " ").split()
        self.pos = end + 1
        try:
            arr = (np.array([int(t, 0) for t in body], dtype=np.int64) if integer
                   else np.array(body, dtype=np.float64))
        except ValueError:
            bad = next(t for t in body if not _is_number(t, integer))
            self.error(f"expected numbers in {what}, found {bad!r}", start)
        if width > 1:
            if arr.size % width:
                self.error(f"{what}: {arr.size} numbers is not a multiple of {width}", start)
            arr = arr.reshape(-1, width)
        return arr

    def skip_value(self):
        """Skip the value of an unknown field: a bracketed list, a string, or a run of words
        up to the next word that starts a field (a letter after numbers) or the brace."""
        c = self.peek()
        if c == "[":
            end = self.text.find("]", self.pos)
            self.pos = len(self.text) if end < 0 else end + 1
            return
        if c == '"':
            self.string("value")
            return
        if c == "(":
            end = self.text.find(")", self.pos)
            self.pos = len(self.text) if end < 0 else end + 1
            return
        tok = self.word("a value")
        if not _is_number(tok, False):
            return
        while True:
            save = self.pos
            c = self.peek()
            if c in ("}", "") or not _is_number(self.word("a value") if c not in "{[" else "x", False):
                self.pos = save
                return

    def skip_node_body(self, open_pos):
        depth, i, text = 1, self.pos, self.text
        while i < len(text):
            c = text[i]
            if c == '"':
                j = i + 1
                while j < len(text) and text[j] != '"':
                    j += 2 if text[j] == "\\" else 1
                i = j + 1
                continue
            if c == "#":
                j = text.find("\n", i)
                i = len(text) if j < 0 else j
                continue
            if c == "{":
                depth += 1
            elif c == "}":
                depth -= 1
                if depth == 0:
                    self.pos = i + 1
                    return
            i += 1
        self.error("unexpected end of file: '{' opened here is never closed", open_pos)

    # -- nodes ---------------------------------------------------------------------------
    def node(self):
        start = self.pos
        name = self.word("a node")
        if name == "USE":
            ref = self.word("a DEF name after USE")
            if ref not in self.defs:
                self.error(f"USE of unknown name {ref!r}", start)
            return self.defs[ref]
        def_name = None
        if name == "DEF":
            def_name = self.word("a name after DEF")
            name = self.word("a node type")
        open_pos = self.pos
        self.expect("{", f"after {name}")
        line = self.text.count("\n", 0, start) + 1
        n = Node(name, line=line)
        known = _NODE_FIELDS.get(name)
        if known is None:
            self.warn_once(("node", name), f"unknown node {name} skipped")
            self.skip_node_body(open_pos)
        else:
            self.node_body(n, known, open_pos)
        if def_name is not None:
            self.defs[def_name] = n
        return n

    def node_body(self, n, known, open_pos):
        while True:
            c = self.peek()
            if c == "}":
                self.pos += 1
                return
            if c == "":
                self.error(f"unexpected end of file in {n.type} (its '{{' is here)", open_pos)
            save = self.pos
            tok = self.word(f"a field or child of {n.type}")
            if tok in known:
                n.fields[tok] = self.value(known[tok], f"{n.type}.{tok}")
                continue
            if self.peek() == "{" or tok in ("DEF", "USE"):
                self.pos = save
                if n.type not in _GROUPS:
                    self.error(f"{n.type} cannot have children")
                n.children.append(self.node())
                continue
            self.warn_once(("field", n.type, tok), f"unknown field {n.type}.{tok} skipped")
            self.skip_value()

    def file(self):
        roots = []
        while self.peek():
            roots.append(self.node())
        return Node("Separator", children=roots)


def _is_number(tok, integer):
    try:
        int(tok, 0) if integer else float(tok)
        return True
    except ValueError:
        return False


def parse(text, filename="<string>"):
    """Parse VRML 1.0 text: (root Node, warnings)."""
    first = text.split("\n", 1)[0].strip()
    if not first.startswith("#VRML V1.0"):
        m = re.match(r"#VRML\s+(V?\S+)", first)
        found = f"version {m.group(1)}" if m else repr(first[:40])
        raise SceneError(f"{filename}:1:1: not a VRML 1.0 file (header '#VRML V1.0 ascii' "
                         f"expected, found {found})")
    p = _Parser(text, filename)
    p.pos = len(text.split("\n", 1)[0])
    root = p.file()
    return root, p.warnings


# ---- traversal: the state machine of VRML 1.0 -------------------------------------------
@dataclass
class _State:
    matrix: np.ndarray
    coords: np.ndarray
    material: Node = None
    material_binding: str = "OVERALL"
    vertex_ordering: str = "UNKNOWN_ORDERING"
    shape_type: str = "UNKNOWN_SHAPE_TYPE"
    crease_angle: float = 0.5

    def copy(self):
        return _State(self.matrix.copy(), self.coords, self.material, self.material_binding,
                      self.vertex_ordering, self.shape_type, self.crease_angle)


class _Builder:
    def __init__(self, warnings):
        self.warnings = warnings
        self.shapes = []           # (positions, triangles, tri_material, crease, cull, faces)
        self.materials = []
        self._material_ids = {}
        self.lights, self.cameras = [], []
        self._warned = set()

    def warn_once(self, key, msg):
        if key not in self._warned:
            self._warned.add(key)
            self.warnings.append(msg)

    def material_id(self, node, i):
        f = node.fields if node is not None else {}

        def pick(name, default):
            v = f.get(name)
            if v is None or len(v) == 0:
                return default
            return v[min(i, len(v) - 1)]
        m = Material(ambient=tuple(pick("ambientColor", (0.2, 0.2, 0.2))),
                     diffuse=tuple(pick("diffuseColor", (0.8, 0.8, 0.8))),
                     specular=tuple(pick("specularColor", (0.0, 0.0, 0.0))),
                     emissive=tuple(pick("emissiveColor", (0.0, 0.0, 0.0))),
                     shininess=float(pick("shininess", 0.2)),
                     transparency=float(pick("transparency", 0.0)))
        key = (m.ambient, m.diffuse, m.specular, m.emissive, m.shininess, m.transparency)
        if key not in self._material_ids:
            self._material_ids[key] = len(self.materials)
            self.materials.append(m)
        return self._material_ids[key]

    def traverse(self, node, st):
        t, f = node.type, node.fields
        if t == "Separator":
            inner = st.copy()
            for c in node.children:
                self.traverse(c, inner)
        elif t == "TransformSeparator":
            saved = st.matrix.copy()
            for c in node.children:
                self.traverse(c, st)
            st.matrix = saved
        elif t == "Group":
            for c in node.children:
                self.traverse(c, st)
        elif t == "Switch":
            which = int(f.get("whichChild", -1))
            kids = node.children if which == -3 else (
                [node.children[which]] if 0 <= which < len(node.children) else [])
            for c in kids:
                self.traverse(c, st)
        elif t == "Material":
            st.material = node
        elif t == "MaterialBinding":
            st.material_binding = f.get("value", "OVERALL")
        elif t == "Coordinate3":
            st.coords = f.get("point", np.zeros((1, 3)))
        elif t == "ShapeHints":
            st.vertex_ordering = f.get("vertexOrdering", "UNKNOWN_ORDERING")
            st.shape_type = f.get("shapeType", "UNKNOWN_SHAPE_TYPE")
            st.crease_angle = float(f.get("creaseAngle", 0.5))
        elif t in ("Transform", "Translation", "Rotation", "Scale", "MatrixTransform"):
            st.matrix = st.matrix @ _transform_matrix(node)
        elif t == "IndexedFaceSet":
            self.face_set(node, st)
        elif t in ("PerspectiveCamera", "OrthographicCamera"):
            self.camera(node, st)
        elif t in ("DirectionalLight", "PointLight"):
            self.light(node, st)
        elif t in ("Info", "NormalBinding", "Normal"):
            pass

    def face_set(self, node, st):
        idx = np.asarray(node.fields.get("coordIndex", np.array([0])), dtype=np.int64)
        coords = st.coords
        n_coords = len(coords)
        # split at -1 (a missing final -1 is fine), fan-triangulate (robust triangulation:
        # the VRML issue)
        ends = np.flatnonzero(idx < 0)
        bounds = np.r_[-1, ends, len(idx)]
        tris, tri_face, face_no = [], [], 0
        for a, b in zip(bounds[:-1], bounds[1:]):
            face = idx[a + 1:b]
            if len(face) == 0:
                continue
            if face.min() < 0 or face.max() >= n_coords:
                bad = int(face[(face < 0) | (face >= n_coords)][0])
                self.warn_once(("index", node.line),
                               f"IndexedFaceSet (line {node.line}): coordIndex {bad} out of "
                               f"range (there are {n_coords} points); face skipped")
                face_no += 1
                continue
            for k in range(1, len(face) - 1):
                tris.append((face[0], face[k], face[k + 1]))
                tri_face.append(face_no)
            face_no += 1
        if not tris:
            return
        tris = np.array(tris, dtype=np.int64)
        tri_face = np.array(tri_face)
        binding = st.material_binding
        mat_index = node.fields.get("materialIndex", np.array([-1]))
        n_mat = max(1, len(st.material.fields.get("diffuseColor", [0])) if st.material else 1)
        if binding in ("PER_FACE", "PER_PART"):
            face_mat = np.minimum(np.arange(face_no), n_mat - 1)
        elif binding in ("PER_FACE_INDEXED", "PER_PART_INDEXED") and mat_index.min() >= 0:
            face_mat = np.clip(mat_index[np.minimum(np.arange(face_no), len(mat_index) - 1)],
                               0, n_mat - 1)
        elif binding in ("PER_VERTEX", "PER_VERTEX_INDEXED"):
            self.warn_once("per_vertex", f"MaterialBinding {binding}: one material per face "
                           "(that of its first vertex) for now")
            first = idx[np.r_[0, ends + 1][:face_no].clip(max=len(idx) - 1)]
            face_mat = np.clip(first, 0, n_mat - 1)
        else:
            face_mat = np.zeros(face_no, np.int64)
        ids = {}
        for m in np.unique(face_mat):
            ids[int(m)] = self.material_id(st.material, int(m))
        tri_mat = np.array([ids[int(face_mat[fno])] for fno in tri_face], np.int32)

        world = math3d.transform_points(st.matrix, coords)
        flip = (st.vertex_ordering == "CLOCKWISE") != (np.linalg.det(st.matrix[:3, :3]) < 0)
        if flip:
            tris = tris[:, [0, 2, 1]]
        known = st.vertex_ordering in ("CLOCKWISE", "COUNTERCLOCKWISE")
        cull = known and st.shape_type == "SOLID"
        self.shapes.append((world, tris, tri_mat, st.crease_angle, cull, tri_face))

    def camera(self, node, st):
        f = node.fields
        pos = math3d.transform_points(st.matrix, [f.get("position", (0, 0, 1))])[0]
        ori = f.get("orientation", np.array([0, 0, 1, 0.0]))
        rot = st.matrix[:3, :3] @ math3d.rotate_axis_angle(ori[:3], ori[3])[:3, :3]
        u, _, vt = np.linalg.svd(rot)          # drop any scale of the current transform
        from .model import _axis_angle_from_matrix
        orientation = _axis_angle_from_matrix(u @ vt)
        common = dict(position=tuple(pos), orientation=orientation,
                      focal_distance=float(f.get("focalDistance", 5.0)))
        if node.type == "PerspectiveCamera":
            cam = PerspectiveCamera(height_angle=float(f.get("heightAngle", 0.785398)), **common)
        else:
            cam = OrthographicCamera(height=float(f.get("height", 2.0)), **common)
        self.cameras.append(cam)

    def light(self, node, st):
        f = node.fields
        common = dict(color=tuple(f.get("color", (1.0, 1.0, 1.0))),
                      intensity=float(f.get("intensity", 1.0)), on=bool(f.get("on", True)))
        if node.type == "DirectionalLight":
            d = st.matrix[:3, :3] @ np.asarray(f.get("direction", (0, 0, -1.0)))
            self.lights.append(DirectionalLight(direction=tuple(d), **common))
        else:
            loc = math3d.transform_points(st.matrix, [f.get("location", (0, 0, 1.0))])[0]
            self.lights.append(PointLight(location=tuple(loc), **common))

    def scene(self, name):
        positions, normals, vmat, tris, tmat, cull = [], [], [], [], [], []
        base = 0
        for world, t, tm, crease, c, faces in self.shapes:
            corner_n = crease_normals(world, t, crease, faces).reshape(-1, 3)
            corner_p = t.reshape(-1)
            corner_m = np.repeat(tm, 3)
            key = np.column_stack([corner_p.astype(np.float64), corner_n, corner_m])
            uniq, inverse = np.unique(key, axis=0, return_inverse=True)
            inverse = inverse.reshape(-1)
            positions.append(world[uniq[:, 0].astype(np.int64)])
            normals.append(uniq[:, 1:4])
            vmat.append(uniq[:, 4].astype(np.int32))
            tris.append(inverse.reshape(-1, 3) + base)
            tmat.append(tm)
            cull.append(np.full(len(t), c))
            base += len(uniq)
        if not self.shapes:
            return Scene(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), np.int32),
                         materials=self.materials or [Material()], lights=self.lights,
                         cameras=self.cameras, warnings=self.warnings, name=name)
        return Scene(np.concatenate(positions), np.concatenate(normals), np.concatenate(tris),
                     triangle_material=np.concatenate(tmat),
                     vertex_material=np.concatenate(vmat), triangle_cull=np.concatenate(cull),
                     materials=self.materials, lights=self.lights, cameras=self.cameras,
                     warnings=self.warnings, name=name)


def _transform_matrix(node):
    f, t = node.fields, node.type
    if t == "Translation":
        return math3d.translate(f.get("translation", (0, 0, 0)))
    if t == "Rotation":
        r = f.get("rotation", (0, 0, 1, 0))
        return math3d.rotate_axis_angle(r[:3], r[3])
    if t == "Scale":
        return math3d.scale(f.get("scaleFactor", (1, 1, 1)))
    if t == "MatrixTransform":
        m = np.asarray(f.get("matrix", np.eye(4).reshape(-1))).reshape(4, 4)
        return m.T                              # row-major with translation in the last row
    # Transform = T C R SR S SR^-1 C^-1
    tr = math3d.translate(f.get("translation", (0, 0, 0)))
    c = np.asarray(f.get("center", (0, 0, 0)), float)
    r = f.get("rotation", (0, 0, 1, 0))
    so = f.get("scaleOrientation", (0, 0, 1, 0))
    sr = math3d.rotate_axis_angle(so[:3], so[3])
    return (tr @ math3d.translate(c) @ math3d.rotate_axis_angle(r[:3], r[3]) @ sr
            @ math3d.scale(f.get("scaleFactor", (1, 1, 1))) @ np.linalg.inv(sr)
            @ math3d.translate(-c))


def loads(text, filename="<string>"):
    """A :class:`Scene` from VRML 1.0 text."""
    root, warnings = parse(text, filename)
    b = _Builder(list(warnings))
    b.traverse(root, _State(np.eye(4), np.zeros((1, 3))))
    return b.scene(Path(filename).name)


def load(path):
    """Read a VRML 1.0 file (plain or gzip-compressed) into a :class:`Scene`."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SceneError(f"{path}: cannot read ({exc.strerror})") from None
    if data[:2] == b"\x1f\x8b":
        try:
            data = gzip.decompress(data)
        except OSError as exc:
            raise SceneError(f"{path}: broken gzip data ({exc})") from None
    text = data.decode("utf-8", errors="replace").replace("\r\n", "\n").replace("\r", "\n")
    return loads(text, str(path))
