"""VRML 1.0 syntax: text -> tree of :class:`Node`.

An iterative recursive-descent parser (an explicit stack, so tens of thousands of nested
Separators cannot overflow Python's stack).  Large numeric lists are parsed in bulk by numpy.
Errors are :class:`ParseError` with file, line and column; what can be skipped is skipped with
a warning (unknown nodes without a description, unknown fields)."""
import re
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParseError

# field type of every field of every standard node
NODE_FIELDS = {
    "AsciiText": {"string": "MFString", "spacing": "SFFloat", "justification": "SFEnum",
                  "width": "MFFloat"},
    "Cone": {"parts": "SFBitMask", "bottomRadius": "SFFloat", "height": "SFFloat"},
    "Coordinate3": {"point": "MFVec3f"},
    "Cube": {"width": "SFFloat", "height": "SFFloat", "depth": "SFFloat"},
    "Cylinder": {"parts": "SFBitMask", "radius": "SFFloat", "height": "SFFloat"},
    "DirectionalLight": {"on": "SFBool", "intensity": "SFFloat", "color": "SFColor",
                         "direction": "SFVec3f"},
    "FontStyle": {"size": "SFFloat", "family": "SFEnum", "style": "SFBitMask"},
    "Group": {},
    "IndexedFaceSet": {"coordIndex": "MFLong", "materialIndex": "MFLong",
                       "normalIndex": "MFLong", "textureCoordIndex": "MFLong"},
    "IndexedLineSet": {"coordIndex": "MFLong", "materialIndex": "MFLong",
                       "normalIndex": "MFLong", "textureCoordIndex": "MFLong"},
    "Info": {"string": "SFString"},
    "LOD": {"range": "MFFloat", "center": "SFVec3f"},
    "Material": {"ambientColor": "MFColor", "diffuseColor": "MFColor",
                 "specularColor": "MFColor", "emissiveColor": "MFColor",
                 "shininess": "MFFloat", "transparency": "MFFloat"},
    "MaterialBinding": {"value": "SFEnum"},
    "MatrixTransform": {"matrix": "SFMatrix"},
    "Normal": {"vector": "MFVec3f"},
    "NormalBinding": {"value": "SFEnum"},
    "OrthographicCamera": {"position": "SFVec3f", "orientation": "SFRotation",
                           "focalDistance": "SFFloat", "height": "SFFloat"},
    "PerspectiveCamera": {"position": "SFVec3f", "orientation": "SFRotation",
                          "focalDistance": "SFFloat", "heightAngle": "SFFloat"},
    "PointLight": {"on": "SFBool", "intensity": "SFFloat", "color": "SFColor",
                   "location": "SFVec3f"},
    "PointSet": {"startIndex": "SFLong", "numPoints": "SFLong"},
    "Rotation": {"rotation": "SFRotation"},
    "Scale": {"scaleFactor": "SFVec3f"},
    "Separator": {"renderCulling": "SFEnum"},
    "ShapeHints": {"vertexOrdering": "SFEnum", "shapeType": "SFEnum", "faceType": "SFEnum",
                   "creaseAngle": "SFFloat"},
    "Sphere": {"radius": "SFFloat"},
    "SpotLight": {"on": "SFBool", "intensity": "SFFloat", "color": "SFColor",
                  "location": "SFVec3f", "direction": "SFVec3f", "dropOffRate": "SFFloat",
                  "cutOffAngle": "SFFloat"},
    "Switch": {"whichChild": "SFLong"},
    "Texture2": {"filename": "SFString", "image": "SFImage", "wrapS": "SFEnum",
                 "wrapT": "SFEnum"},
    "Texture2Transform": {"translation": "SFVec2f", "rotation": "SFFloat",
                          "scaleFactor": "SFVec2f", "center": "SFVec2f"},
    "TextureCoordinate2": {"point": "MFVec2f"},
    "Transform": {"translation": "SFVec3f", "rotation": "SFRotation",
                  "scaleFactor": "SFVec3f", "scaleOrientation": "SFRotation",
                  "center": "SFVec3f"},
    "TransformSeparator": {},
    "Translation": {"translation": "SFVec3f"},
    "WWWAnchor": {"name": "SFString", "description": "SFString", "map": "SFEnum"},
    "WWWInline": {"name": "SFString", "bboxSize": "SFVec3f", "bboxCenter": "SFVec3f"},
}

_SF_COUNT = {"SFFloat": 1, "SFLong": 1, "SFVec2f": 2, "SFVec3f": 3, "SFColor": 3,
             "SFRotation": 4, "SFMatrix": 16}
_MF_WIDTH = {"MFFloat": 1, "MFLong": 1, "MFVec2f": 2, "MFVec3f": 3, "MFColor": 3,
             "MFRotation": 4}
_ALL_TYPES = set(_SF_COUNT) | set(_MF_WIDTH) | {"SFBool", "SFEnum", "SFBitMask", "SFString",
                                                "MFString", "SFImage", "MFEnum", "MFBitMask",
                                                "SFNode", "MFNode"}
_WORD = re.compile(r'[^\s,{}\[\]"#()|]+')
_SKIP = re.compile(r'(?:[\s,]+|#[^\n\r]*)*')
_OCTAL = re.compile(r'[+-]?0[0-7]+$')
_IMAGE_INT = re.compile(r'(?:[\s,]+|#[^\n\r]*)*(0[xX][0-9a-fA-F]+|[+-]?\d+)')


@dataclass(eq=False)
class Node:
    type: str
    fields: dict = field(default_factory=dict)
    children: list = field(default_factory=list)
    line: int = 0
    filename: str = ""
    is_a: str = ""          # a standard node type this extension node stands for

    @property
    def kind(self):
        return self.is_a or self.type


def parse_int(tok):
    if _OCTAL.match(tok):
        return int(tok, 8)
    return int(tok, 0)


INT_RANGE = 2**31           # SFLong is 32-bit


def _is_int(tok):
    try:
        return abs(parse_int(tok)) < INT_RANGE
    except ValueError:
        return False


def _is_float(tok):
    try:
        float(tok)
        return True
    except ValueError:
        return False


def _is_number(tok):
    try:
        float(tok)
        return True
    except ValueError:
        try:
            parse_int(tok)
            return True
        except ValueError:
            return False


class Parser:
    def __init__(self, text, filename, log):
        self.text, self.filename, self.pos = text, filename, 0
        self.defs = {}
        self.log = log

    # -- positions and messages ----------------------------------------------------------
    def line_col(self, pos):
        line = self.text.count("\n", 0, pos) + 1
        return line, pos - (self.text.rfind("\n", 0, pos) + 1) + 1

    def where(self, pos=None):
        line, col = self.line_col(self.pos if pos is None else pos)
        return f"{self.filename}:{line}:{col}"

    def error(self, msg, pos=None):
        line, col = self.line_col(self.pos if pos is None else pos)
        raise ParseError(self.filename, line, col, msg)

    def found(self):
        if self.pos >= len(self.text):
            return "end of file"
        m = _WORD.match(self.text, self.pos)
        return repr(m.group(0) if m else self.text[self.pos])

    # -- tokens --------------------------------------------------------------------------
    def skip(self):
        self.pos = _SKIP.match(self.text, self.pos).end()

    def peek(self):
        self.skip()
        return self.text[self.pos] if self.pos < len(self.text) else ""

    def word(self, what):
        self.skip()
        m = _WORD.match(self.text, self.pos)
        if not m:
            self.error(f"expected {what}, found {self.found()}")
        self.pos = m.end()
        return m.group(0)

    def expect(self, ch, what):
        if self.peek() != ch:
            self.error(f"expected '{ch}' {what}, found {self.found()}")
        self.pos += 1

    def number(self, what, integer=False):
        start = self.pos
        tok = self.word(f"a number for {what}")
        if integer:
            if not _is_int(tok):
                self.error(f"expected an integer for {what}, found {tok!r}", start)
            return parse_int(tok)
        try:
            return float(tok)
        except ValueError:
            try:
                return float(parse_int(tok))
            except ValueError:
                self.error(f"expected a number for {what}, found {tok!r}", start)

    def string(self, what):
        if self.peek() == '"':
            start = self.pos
            out, i, text = [], self.pos + 1, self.text
            while i < len(text):
                j = text.find('"', i)
                k = text.find("\\", i)
                if j < 0:
                    break
                if 0 <= k < j:
                    out.append(text[i:k])
                    out.append(text[k + 1:k + 2])
                    i = k + 2
                    continue
                out.append(text[i:j])
                self.pos = j + 1
                return "".join(out)
            self.error(f"unterminated string in {what}", start)
        return self.word(f"a string for {what}")

    # -- values --------------------------------------------------------------------------
    def value(self, ftype, what):
        if ftype in _SF_COUNT:
            vals = [self.number(what, ftype == "SFLong") for _ in range(_SF_COUNT[ftype])]
            return vals[0] if len(vals) == 1 else np.array(vals, dtype=np.float64)
        if ftype in _MF_WIDTH:
            return self.mf_numbers(ftype, what)
        if ftype == "SFBool":
            start = self.pos
            tok = self.word(f"TRUE or FALSE for {what}")
            if tok in ("TRUE", "1"):
                return True
            if tok in ("FALSE", "0"):
                return False
            self.error(f"expected TRUE or FALSE for {what}, found {tok!r}", start)
        if ftype in ("SFEnum", "MFEnum") and self.peek() != "[":
            return self.word(f"a value for {what}")
        if ftype in ("SFBitMask", "MFBitMask"):
            return self.bitmask(what)
        if ftype == "SFString":
            return self.string(what)
        if ftype in ("MFString", "MFEnum"):
            return self.mf_list(lambda: self.string(what), what)
        if ftype == "SFImage":
            return self.image(what)
        self.error(f"{what}: field type {ftype} is not supported")

    def delimited(self, opening, what, read_item, separator=None):
        """Items read by ``read_item`` after the ``opening`` character (consumed here) up to
        its closing one; ``separator`` characters between items are skipped."""
        close = {"[": "]", "(": ")"}[opening]
        start = self.pos
        self.expect(opening, f"in {what}")
        out = []
        while True:
            c = self.peek()
            if c == close:
                self.pos += 1
                return out
            if c == "":
                self.error(f"unterminated '{opening}' in {what}", start)
            if separator is not None and c == separator:
                self.pos += 1
                continue
            out.append(read_item())

    def bitmask(self, what):
        if self.peek() != "(":
            return {self.word(f"a value for {what}")}
        return set(self.delimited("(", what, lambda: self.word(f"a flag name in {what}"), "|"))

    def mf_list(self, one, what):
        if self.peek() != "[":
            return [one()]
        return self.delimited("[", what, one)

    def mf_numbers(self, ftype, what):
        width = _MF_WIDTH[ftype]
        integer = ftype == "MFLong"
        dtype = np.int64 if integer else np.float64
        if self.peek() != "[":
            vals = [self.number(what, integer) for _ in range(width)]
            arr = np.array(vals, dtype=dtype)
            return arr.reshape(-1, width) if width > 1 else arr
        start = self.pos
        end = self.text.find("]", start)
        if end < 0:
            self.error(f"unterminated '[' in {what}", start)
        body = self.text[start + 1:end]
        if "#" in body:
            body = re.sub(r"#[^\n\r]*", " ", body)
        arr = None
        if "x" not in body and "X" not in body:
            flat = body.replace(",", " ")
            # integer lists parse as integers (faster); a '.' or exponent needs floats
            as_int = integer and "." not in flat and "e" not in flat and "E" not in flat
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("error")
                    arr = np.fromstring(flat, dtype=np.int64 if as_int else np.float64, sep=" ")
            except (ValueError, DeprecationWarning):
                arr = None
        if integer and arr is not None and arr.dtype != np.int64:
            # floats in an integer list: only whole numbers in range pass
            if not (np.isfinite(arr).all() and (arr == np.round(arr)).all()
                    and (np.abs(arr) < INT_RANGE).all()):
                arr = None                    # locate the bad value below
            else:
                arr = arr.astype(np.int64)
        if arr is None:                       # hex/octal values, or an error to locate
            toks = body.replace(",", " ").split()
            valid = _is_int if integer else _is_number
            bad = next((t for t in toks if not valid(t)), None)
            if bad is not None:
                off = self.text.find(bad, start)
                kind = "an integer" if integer else "a number"
                self.error(f"expected {kind} for {what}, found {bad!r}", off)
            arr = (np.array([parse_int(t) for t in toks], np.int64) if integer
                   else np.array([float(t) if _is_float(t) else float(parse_int(t))
                                  for t in toks], np.float64))
        self.pos = end + 1
        if width > 1:
            if arr.size % width:
                self.error(f"{what}: {arr.size} numbers is not a multiple of {width}", start)
            arr = arr.reshape(-1, width)
        return arr

    def image(self, what):
        w = self.number(what, True)
        h = self.number(what, True)
        nc = self.number(what, True)
        n = w * h
        if w < 0 or h < 0 or not (0 <= nc <= 4):
            self.error(f"{what}: bad image size {w} {h} {nc}")
        vals = np.empty(n, np.int64)
        pos = self.pos
        for i in range(n):
            m = _IMAGE_INT.match(self.text, pos)
            if not m:
                self.pos = _SKIP.match(self.text, pos).end()
                self.error(f"{what}: expected pixel {i + 1} of {n}, found {self.found()}")
            vals[i] = parse_int(m.group(1))
            pos = m.end()
        self.pos = pos
        return (w, h, nc, vals)

    def skip_value(self):
        """Skip the value of an unknown field: a bracketed list, a string, a parenthesised
        mask, or a word followed by any further numbers."""
        c = self.peek()
        if c in "[(":
            close = "]" if c == "[" else ")"
            end = self.text.find(close, self.pos)
            if end < 0:
                self.error(f"unterminated '{c}'")
            self.pos = end + 1
            return
        if c == '"':
            self.string("a value")
            return
        tok = self.word("a value")
        if not _is_number(tok):
            return
        while True:
            save = self.pos
            c = self.peek()
            if c in ("}", "", "{", "[", '"'):
                self.pos = save
                return
            m = _WORD.match(self.text, self.pos)
            if not m or not _is_number(m.group(0)):
                self.pos = save
                return
            self.pos = m.end()

    def skip_node_body(self, open_pos, type_name):
        depth, i, text = 1, self.pos, self.text
        n = len(text)
        while i < n:
            c = text[i]
            if c == '"':
                j = i + 1
                while j < n and text[j] != '"':
                    j += 2 if text[j] == "\\" else 1
                i = j + 1
                continue
            if c == "#":
                j = text.find("\n", i)
                i = n if j < 0 else j
                continue
            if c == "{":
                depth += 1
            elif c == "}":
                depth -= 1
                if depth == 0:
                    self.pos = i + 1
                    return
            i += 1
        self.error(f"unexpected end of file in {type_name}: its '{{' here is never closed",
                   open_pos)

    def field_declarations(self):
        """``fields [ SFFloat width, MFColor c ]`` of a self-describing node."""
        pairs = self.delimited("[", "field declarations",
                               lambda: (self.word("a field type"), self.word("a field name")))
        return {name: (ftype if ftype in _ALL_TYPES else "unknown") for ftype, name in pairs}

    # -- the tree ------------------------------------------------------------------------
    def parse(self):
        root = Node("Separator", line=1, filename=self.filename)
        # stack entries: (node, field table, position of its '{', DEF name)
        stack = [(root, None, 0, None)]
        while True:
            node, table, open_pos, def_name = stack[-1]
            c = self.peek()
            if c == "}":
                if len(stack) == 1:
                    self.error("unexpected '}' outside any node")
                self.pos += 1
                stack.pop()
                if def_name is not None:
                    self.defs[def_name] = node
                continue
            if c == "":
                if len(stack) > 1:
                    self.error(f"unexpected end of file in {node.type}: its '{{' is here",
                               open_pos)
                return root
            start = self.pos
            tok = self.word(f"a field or child of {node.type}" if len(stack) > 1 else "a node")
            if table is not None and tok in table and self.peek() != "{":
                ftype = table[tok]
                if ftype == "unknown":
                    self.skip_value()
                else:
                    node.fields[tok] = self.value(ftype, f"{node.type}.{tok}")
                continue
            if tok == "USE":
                ref = self.word("a name after USE")
                if ref not in self.defs:
                    self.error(f"USE of unknown name {ref!r}", start)
                node.children.append(self.defs[ref])
                continue
            name = None
            if tok == "DEF":
                name = self.word("a name after DEF")
                tok = self.word("a node type after DEF")
            if self.peek() != "{":
                if len(stack) == 1 or name is not None:
                    self.error(f"expected '{{' after {tok}, found {self.found()}")
                self.log.warn(("field", node.type, tok),
                              f"{self.where(start)}: unknown field {node.type}.{tok} skipped")
                self.skip_value()
                continue
            brace = self.pos
            self.pos += 1
            line, _ = self.line_col(start)
            child = Node(tok, line=line, filename=self.filename)
            child_table = NODE_FIELDS.get(tok)
            save = self.pos
            if self.peek() and _WORD.match(self.text, self.pos) and \
                    _WORD.match(self.text, self.pos).group(0) == "fields":
                self.word("fields")
                declared = self.field_declarations()
                child_table = dict(child_table or {}, **declared)
                child_table.setdefault("isA", "MFString")
            else:
                self.pos = save
            if child_table is None:
                self.log.warn(("node", tok), f"{self.where(start)}: unknown node {tok} skipped")
                self.skip_node_body(brace, tok)
                if name is not None:
                    self.defs[name] = child
                continue
            node.children.append(child)
            stack.append((child, child_table, brace, name))

    def resolve_is_a(self, root):
        """Extension nodes naming a standard type in ``isA`` act as that type."""
        seen, todo = set(), [root]
        while todo:
            n = todo.pop()
            if id(n) in seen:
                continue
            seen.add(id(n))
            if n.type not in NODE_FIELDS:
                for t in n.fields.get("isA", []):
                    if t in NODE_FIELDS:
                        n.is_a = t
                        break
                else:
                    self.log.warn(("node", n.type), f"{n.filename}:{n.line}: node {n.type} "
                                  "(self-described) has no known isA type; ignored")
            todo.extend(n.children)


def parse_text(text, filename, log):
    """Parse VRML 1.0 text (header included): the root Node (a Separator of the roots)."""
    first = text.split("\n", 1)[0].strip()
    if not first.startswith("#VRML V1.0"):
        m = re.match(r"#VRML\s+(V?\S+)", first)
        found = f"version {m.group(1)}" if m else repr(first[:40])
        raise ParseError(filename, 1, 1, "not a VRML 1.0 file (header '#VRML V1.0 ascii' "
                         f"expected, found {found})")
    p = Parser(text, filename, log)
    p.pos = len(text.split("\n", 1)[0])
    root = p.parse()
    p.resolve_is_a(root)
    return root
