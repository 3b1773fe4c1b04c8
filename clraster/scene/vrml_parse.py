"""VRML 1.0 syntax: text -> tree of :class:`Node`.

An iterative parser (an explicit stack, so hundreds of thousands of nested Separators cannot
overflow Python's stack) whose cost is linear in the text: tokens are found by regular
expressions, numeric lists go to numpy in blocks of at most :data:`NUMBER_BLOCK_CHARS`
characters, unknown nodes are skipped brace to brace, and line and column numbers are worked
out only when a message or a node's ``line`` asks for them (the line starts of a file are
indexed once, on the first such question, then bisected).  A Separator, Group or
TransformSeparator of simple leaves (plain fields, no comments, strings only quoted file names
and the like, USEs of nodes DEF'd before it: how exporters write shapes) is read whole, by a
template shared by the bodies equal to it but for their digits and list contents (and, once
a file has made a few templates, the widths and signs of its runs of number words), to the
same nodes, values, DEF names and messages as token by token; the templates used last are
tried first by comparing the body's text outside its lists, digits read as '0', with theirs
(a few C-level comparisons a body, in ASCII text).

Errors are :class:`ParseError` with file, line and column; every token a message quotes goes
through :func:`clraster.errors.quote`.  What can be skipped is skipped with a warning (unknown
nodes without a description, unknown fields).

Numbers: SFFloat and the MF float types take decimal numbers with optional sign, fraction and
exponent, ``nan`` and ``inf`` (the builder drops the triangles they touch) and integers in any
SFLong notation; SFLong takes decimal, hex (``0x1F``) and octal (``017``) integers below 2^31
in magnitude, and whole numbers written as floats in integer lists.  Anything else in a list
(``1..2``, ``--1``, ``1e``, a stray word) is an error naming the token.  SFImage pixels are
32-bit integers (``-2^31`` to ``2^32 - 1``, hex or decimal, at most 10 digits); the texture
takes from each pixel the bytes its component count uses."""
import bisect
import itertools
import operator
import re
from typing import NamedTuple

import numpy as np

from ..errors import ParseError, printable, quote
from . import collector
from .decimals import read_decimals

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
_SF_VECTOR = {"SFVec2f", "SFVec3f", "SFColor", "SFRotation", "SFMatrix"}
_MF_WIDTH = {"MFFloat": 1, "MFLong": 1, "MFVec2f": 2, "MFVec3f": 3, "MFColor": 3,
             "MFRotation": 4}
_ALL_TYPES = set(_SF_COUNT) | set(_MF_WIDTH) | {"SFBool", "SFEnum", "SFBitMask", "SFString",
                                                "MFString", "SFImage", "MFEnum", "MFBitMask",
                                                "SFNode", "MFNode"}
INT_RANGE = 2**31           # SFLong is 32-bit
#: characters of a numeric list handed to numpy at once: bounds the temporary copies
NUMBER_BLOCK_CHARS = 1 << 20
#: characters of a large numeric list read at once: the block's copies (its text, bytes,
#: token marks) stay small enough that the C allocator reuses their memory from block to
#: block; blocks of 1 MB were each given fresh pages (70,000 page faults, 15-20% of
#: reading a 40 MB mesh)
LIST_BLOCK_CHARS = 1 << 18
#: numeric lists up to this many characters are read in batches, many per numpy call
SMALL_LIST_CHARS = 4096
#: bodies of groups up to this many characters are tried by :meth:`Parser.simple_group`
GROUP_BODY_CHARS = 4 * SMALL_LIST_CHARS
#: distinct group bodies (up to their digits and lists) a file gets templates for
TEMPLATE_KEYS = 256
#: templates whose needles a group body is tried against before its key is worked out
RECENT_TEMPLATES = 4
#: characters of text whose digits are turned to '0' at once for those needles
ZERO_WINDOW_CHARS = 1 << 20
#: groups read token by token (each costs a template's look-up besides) after which, while
#: they outnumber those read by template, a file's groups are no longer tried
TEMPLATE_MISSES = 32
#: templates made in a file after which bodies are cut at runs of number words outside lists
#: too (each run a match more a body; bodies whose runs differ in width then share one)
RUN_CUTS_AFTER = 8
#: the longest run of number words cut out (a MatrixTransform's 16 and then some): a body
#: with a longer one is cut at its lists only (each length is a pattern compiled once)
MAX_RUN_WORDS = 32

# whitespace, commas and comments between tokens; a word (a name or a number)
_SKIP_RE = r'(?:[\s,]++|#[^\n\r]*+)*+'
_WORD_RE = r'[^\s,{}\[\]"#()|]++'
_SKIP = re.compile(_SKIP_RE)
_WORD = re.compile(_WORD_RE)
# the next token: a word and, when a '{' follows it, that brace (the match then ends after
# the brace, else at the next token); or one other character; or the end of the text
_TOKEN = re.compile(_SKIP_RE + r'(?:(' + _WORD_RE + r')' + _SKIP_RE + r'(\{)?|(.)|\Z)', re.S)
# what follows DEF: a name, a node type and its '{'
_DEF_NODE = re.compile("(" + _WORD_RE + ")" + _SKIP_RE + "(" + _WORD_RE + ")" + _SKIP_RE + r"\{")
# n words in a row, for the fixed-size numeric fields
_WORDS = {n: re.compile(_SKIP_RE.join(["(" + _WORD_RE + ")"] * n)) for n in (2, 3, 4, 16)}
_STRING = re.compile(r'"((?:[^"\\]++|\\.)*+)"', re.S)
_ESCAPE = re.compile(r'\\(.)', re.S)
_COMMENT = re.compile(r'#[^\n\r]*+')
# the inside of a '[' list, comments (which may hold ']') and strings skipped whole
_BRACKET_BODY = re.compile(r'(?:[^\]"#]++|"(?:[^"\\]++|\\.)*+"|#[^\n\r]*+)*+', re.S)
_PAREN_BODY = re.compile(r'(?:[^)"#]++|"(?:[^"\\]++|\\.)*+"|#[^\n\r]*+)*+', re.S)
# the text of a skipped node up to its next brace, strings and comments skipped whole
_TO_BRACE = re.compile(r'(?:[^{}"#]++|"(?:[^"\\]++|\\.)*+"|#[^\n\r]*+)*+', re.S)
_LIST_ITEM = re.compile(r'[^\s,]+')
_SEPARATOR = re.compile(r'[\s,]')
_OCTAL = re.compile(r'[+-]?0[0-7]+')
_INT_TOKEN = re.compile(r'[+-]?\d+')
_FLOAT_TOKEN = re.compile(r'[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|nan|inf(?:inity)?)',
                          re.I)
_HEX_TOKEN = re.compile(r'[+-]?0[xX][0-9a-fA-F]+')
_NUMBERS_AFTER = re.compile(r'(?:' + _SKIP_RE + r'(?:[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?'
                            r'|0[xX][0-9a-fA-F]+|nan|inf(?:inity)?))(?![^\s,{}\[\]"#()|]))*+',
                            re.I)
# an SFImage pixel: hex or decimal, short enough to be a 32-bit value or close to one
_PIXEL_RE = r'(?:0[xX][0-9a-fA-F]{1,8}|[+-]?\d{1,10})(?![^\s,{}\[\]"#()|])'
_PIXELS = re.compile(_SKIP_RE + "(" + _PIXEL_RE + ")")
_PIXEL_RUN = re.compile("(?:" + _SKIP_RE + _PIXEL_RE + ")*+")
# a string a template reads: quoted, without escapes, spaces, commas or the characters that
# end a word
_SIMPLE_STRING_RE = r'"[^"\\\s,{}\[\]#()|]*+"'
_SIMPLE_STRING = re.compile(_SIMPLE_STRING_RE)
# a group body of simple leaves: no comment, mask or list outside a leaf's lists, strings
# only simple ones inside a leaf (what a list holds is numpy's to read, as in parse_tree, but
# for comments: checked apart); and its cut at lists (each list, brackets included, a part)
_LEAF_TEXT_RE = r'(?:[^{}\[\]"#()|]++|' + _SIMPLE_STRING_RE + r')*+'
_LEAF_BODY_RE = r'\{(?:' + _LEAF_TEXT_RE + r'\[[^\]]*+\])*+' + _LEAF_TEXT_RE + r'\}'
_SIMPLE_GROUP = re.compile(r'(?:[^{}\[\]"#()|]*+' + _LEAF_BODY_RE + r')*+[^{}\[\]"#()|]*+\}')
# a number word, and a run of them outside a list that starts a token: where a template cuts
# a body besides its lists (the runs' widths and signs differ from body to body: an
# exporter's transforms, sizes, colours)
_NUMBER_WORD_RE = r'[-+.\d][^\s,{}\[\]"#()|]*+'
_LIST_CUT = re.compile(r'(\[[^\]]*+\])')
_LIST_AND_RUN_CUT = re.compile(r'(\[[^\]]*+\]|(?<![^\s,])' + _NUMBER_WORD_RE + r'(?:[\s,]++'
                               + _NUMBER_WORD_RE + r')*+)')
_RUNS_OF = {}                     # n -> a run of exactly n number words (see _run_of)
_DIGIT = re.compile(r'[0-9]')
# a group body's key: its text outside lists, every digit a '0' (bytes of its UTF-8)
_DIGITS_TO_ZERO = bytes(48 if 49 <= i <= 57 else i for i in range(256))
# a simple leaf node's body: no child, comment or mask, strings simple ones; each field a
# name and a bracketed list without nested brackets (group 2: its inside), or a word and the
# number words after it (group 3: the words, group 4: the first)
_NOT_LEAF = re.compile(r'[{#()|]')
_LEAF_FIELD = re.compile(r'[\s,]*+([^\s,\[\]]++)[\s,]*+(?:\[([^\[\]]*+)\]|(([^\s,\[\]]++)'
                         r'(?:[\s,]++[-+.\d][^\s,\[\]]*+)*+))')
_HEADER_INDENT = re.compile(r'[ \t]*')
_HEADER_VERSION = re.compile(r'[ \t]*#VRML[ \t]+(V?\d[\w.]{0,15})')
# numeric lists for numpy: separators become spaces; the class string marks token characters
_SEPARATORS = " \t\n\r\v\f\x1c\x1d\x1e\x1f,"
_TO_SPACES_BYTES = bytes(32 if chr(i) in _SEPARATORS else i for i in range(256))
_IS_TOKEN_CHAR = bytes(0 if chr(i) in _SEPARATORS else 1 for i in range(256))
_SPACE = 32
_BEGIN = operator.itemgetter(2)               # a deferred record's first character
_INT_BYTES = re.compile(_INT_TOKEN.pattern.encode())
_FLOAT_BYTES = re.compile(_FLOAT_TOKEN.pattern.encode(), re.I)


def _lone_sign(flat):
    """True when the bytes ``flat`` of a numeric list (separators turned to spaces) hold a
    sign standing alone: numpy's integer reading would take it with the number after it
    ("- 3" as -3) and leave the list one number short, so such lists go to the token by
    token reader, which names the sign."""
    return b"- " in flat or b"+ " in flat


class _Untemplated(Exception):
    """A group body a template cannot take (see Parser.group_template)."""


def _run_of(n):
    """The compiled pattern of a run of exactly ``n`` number words, no number word after
    it (as _LIST_AND_RUN_CUT cuts one: the bodies a template takes hold as many in each
    run)."""
    run = _RUNS_OF.get(n)
    if run is None:
        run = _RUNS_OF[n] = re.compile(_NUMBER_WORD_RE + (r'[\s,]++' + _NUMBER_WORD_RE) * (n - 1)
                                       + r'(?![\s,]*+[-+.\d])')
    return run


class _Column(NamedTuple):
    """A numeric list or run of number words of a template's leaf: each body's text of it is
    text[part_at[first_part] + first_at:part_at[end_part] + end_at]."""
    leaf: int                 # the leaf's index in the template
    field: str
    first_part: int
    first_at: int
    end_part: int
    end_at: int
    width: int
    integer: bool
    single: bool              # a single-valued field (SFVec3f ...): a flat array
    bracketed: bool
    node_type: str


def _floats(flat, count):
    """The ``count`` numbers of the bytes ``flat`` of a numeric list (separators turned to
    spaces, its last token checked) as float64: decimal fractions by their digits
    (scene/decimals.py), else numpy's float reading; ValueError at a token it cannot read."""
    arr = read_decimals(flat, count)
    return np.fromstring(flat, np.float64, count=count, sep=" ") if arr is None else arr


def _count_tokens(flat):
    """Tokens in the bytes ``flat`` of a numeric list: starts of runs of non-separators."""
    if not flat:
        return 0
    is_token = np.frombuffer(flat.translate(_IS_TOKEN_CHAR), np.bool_)
    return int(np.count_nonzero(is_token[1:] > is_token[:-1])) + int(is_token[0])


def _joined_numbers(pieces, integer, width, each=None):
    """The numbers of the numeric lists ``pieces`` (texts) read in one numpy call: (the
    values, them as rows of ``width``, the offsets where each piece's values start and the
    end) or None when numpy cannot read them all or a piece's count is not a multiple of
    ``width``.  With ``each``, the tokens every piece is known to hold, the pieces are not
    counted and the offsets are None."""
    joined = " ".join(pieces)
    if not joined.isascii():
        return None
    flat = joined.encode("ascii").translate(_TO_SPACES_BYTES)
    if each is None:
        # a token starts where a space is followed by something else (every separator is
        # a space here)
        u = np.frombuffer(flat, np.uint8)
        starts = np.flatnonzero((u[1:] != _SPACE) & (u[:-1] == _SPACE)) + 1
        if u.size and u[0] != _SPACE:
            starts = np.concatenate([np.zeros(1, np.int64), starts])
        piece_at = np.zeros(len(pieces) + 1, np.int64)
        np.cumsum(np.fromiter(map(len, pieces), np.int64, len(pieces)) + 1,
                  out=piece_at[1:])
        cuts, count = np.searchsorted(starts, piece_at).tolist(), starts.size
    else:
        cuts, count = None, each * len(pieces)
        if each % width:
            return None
    dtype = np.int64 if integer else np.float64
    if count:
        stripped = flat.rstrip(b" ")
        last = stripped[stripped.rfind(b" ") + 1:]
        if not (_INT_BYTES if integer else _FLOAT_BYTES).fullmatch(last):
            return None
        if integer and _lone_sign(flat):
            return None
        try:
            arr = np.fromstring(flat, dtype, count=count, sep=" ") if integer else \
                _floats(flat, count)
        except ValueError:
            return None
        if integer and not (arr.max() < INT_RANGE and arr.min() > -INT_RANGE):
            return None
    else:
        arr = np.zeros(0, dtype)
    if width == 1:
        return arr, arr, cuts
    if cuts is not None and (np.diff(cuts) % width).any():
        return None
    return arr, arr.reshape(-1, width), cuts     # every cut is a multiple of the width


class Source:
    """One file's text and name; the offsets of its line starts are indexed on the first
    question for a line, so parsing costs nothing per node for positions."""
    __slots__ = ("text", "filename", "_line_starts")

    def __init__(self, text, filename):
        self.text, self.filename, self._line_starts = text, filename, None

    def line_col(self, offset):
        """(line, column), both from 1, of the character at ``offset``."""
        starts = self._line_starts
        if starts is None:
            starts = self._line_starts = _line_starts(self.text)
        i = int(np.searchsorted(starts, offset, side="right")) - 1
        return i + 1, offset - int(starts[i]) + 1


def _line_starts(text):
    """Offsets of the first character of every line of ``text`` (lines end at '\\n'), found
    by numpy over the text in blocks of NUMBER_BLOCK_CHARS characters."""
    parts = [np.zeros(1, np.int64)]
    for begin in range(0, len(text), NUMBER_BLOCK_CHARS):
        codes = np.frombuffer(text[begin:begin + NUMBER_BLOCK_CHARS]
                              .encode("utf-32-le", "surrogatepass"), np.uint32)
        parts.append(np.flatnonzero(codes == 10) + (begin + 1))
    return np.concatenate(parts)


class Node:
    """A node of the file: ``type`` (as written), ``fields`` (name -> value), ``children``,
    ``is_a`` (the standard type a self-described extension node stands for), and where it
    starts: ``filename`` and ``line`` (computed when asked, from the file's line index)."""
    __slots__ = ("type", "fields", "children", "is_a", "_source", "_offset", "_line",
                 "_filename")

    def __init__(self, type, fields=None, children=None, line=0, filename="", is_a="",
                 source=None, offset=0):
        self.type = type
        self.fields = {} if fields is None else fields
        self.children = [] if children is None else children
        self.is_a = is_a
        self._source, self._offset, self._line, self._filename = source, offset, line, filename

    @property
    def line(self):
        if self._source is None:
            return self._line
        return self._source.line_col(self._offset)[0]

    @property
    def filename(self):
        return self._filename if self._source is None else self._source.filename

    @property
    def kind(self):
        return self.is_a or self.type

    def __repr__(self):
        return (f"Node({self.type!r}, fields={sorted(self.fields)}, "
                f"children={len(self.children)}, at {self.filename}:{self.line})")


def _leaf_node(node_type, fields, source, offset, _new=Node.__new__, _node=Node):
    """Node(node_type, fields, None, 0, "", "", source, offset) without the call's
    argument handling: what a template makes of each leaf of each body."""
    n = _new(_node)
    n.type, n.fields, n.children, n.is_a = node_type, fields, [], ""
    n._source, n._offset, n._line, n._filename = source, offset, 0, ""
    return n


class Root(Node):
    """The root of a file's tree (a Separator of its top-level nodes) with ``census``: when
    the tree holds no shared node (no USE), no node that picks among its children or reads
    another file (Switch, LOD, WWWInline), no self-described node and no child below a node
    that is not a group, ``(node count, shape nodes in file order)`` -- the whole expanded
    tree, so that a budget check needs no pass over it; else None."""
    __slots__ = ("census",)

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.census = None


#: node types as the parser's census sees them: 1 a shape, 2 a node whose expansion is not
#: its children as written (the census is then dropped)
_CENSUS_ROLE = {"IndexedFaceSet": 1, "Cube": 1, "Sphere": 1, "Cone": 1, "Cylinder": 1,
                "Switch": 2, "LOD": 2, "WWWInline": 2}
#: node types whose children the traversal enters as written
_CENSUS_GROUPS = frozenset(("Separator", "WWWAnchor", "Group", "TransformSeparator"))
#: field tables of the standard node types without children, whose bodies
#: :meth:`Parser.read_leaf` reads whole when they are simple
_LEAF_TABLES = {t: f for t, f in NODE_FIELDS.items()
                if t not in _CENSUS_GROUPS and t not in ("Switch", "LOD")}
#: group types whose bodies :meth:`Parser.simple_group` tries to read by template
_TEMPLATE_GROUPS = frozenset(("Separator", "Group", "TransformSeparator"))
# how a template's field reads a word with digits from each body: as an SFFloat, SFEnum,
# SFBool or SFString (a simple one: its quotes dropped)
_OP_FLOAT, _OP_ENUM, _OP_BOOL, _OP_STRING = range(4)
_OP_READ = {"SFFloat": _OP_FLOAT, "SFEnum": _OP_ENUM, "SFBool": _OP_BOOL,
            "SFString": _OP_STRING}
_BOOL_WORDS = {"TRUE": True, "1": True, "FALSE": False, "0": False}


def parse_int(tok):
    """An SFLong token: decimal, hex (0x..) or octal (leading 0); ValueError if none."""
    if _OCTAL.fullmatch(tok):
        return int(tok, 8)
    if _INT_TOKEN.fullmatch(tok):
        return int(tok, 10)
    if _HEX_TOKEN.fullmatch(tok):
        return int(tok, 16)
    raise ValueError(tok)


def _to_float(tok):
    """A float token of a numeric list (strict grammar, or an SFLong integer), or None."""
    if _FLOAT_TOKEN.fullmatch(tok):
        return float(tok)
    try:
        return float(parse_int(tok))
    except (ValueError, OverflowError):
        return None


def _to_list_int(tok):
    """An integer token of an integer list (an SFLong, or a whole float in range), or None."""
    try:
        v = parse_int(tok)
    except ValueError:
        f = float(tok) if _FLOAT_TOKEN.fullmatch(tok) else None
        if f is None or not (f == f and abs(f) < INT_RANGE and f == round(f)):
            return None
        v = int(f)
    return v if abs(v) < INT_RANGE else None


class Parser:
    """Reads one file's text into a Node tree; ``log`` takes the warnings."""

    def __init__(self, text, filename, log):
        self.text, self.filename, self.pos = text, filename, 0
        self.source = Source(text, filename)
        self.defs = {}
        self.log = log
        self.self_described = []      # extension nodes with a `fields [...]` list, in order
        self.pending, self.pending_chars = [], 0   # small numeric lists not read yet
        self.pending_templates = []   # templates whose bodies' lists are not read yet
        self.templates = {}           # group body key -> template (simple_group), or None
        self.recent_templates = []    # (group type, needles, template), last used first
        self.ascii = text.isascii()   # templates are tried by needles in ASCII text
        self.zeroed, self.zeroed_at = b"", 0    # see template_cuts
        self.template_hits = self.template_misses = 0
        self.cut_runs = False         # see RUN_CUTS_AFTER

    # -- positions and messages ----------------------------------------------------------
    def line_col(self, pos):
        return self.source.line_col(pos)

    def where(self, pos=None):
        line, col = self.line_col(self.pos if pos is None else pos)
        return f"{self.filename}:{line}:{col}"

    def error(self, msg, pos=None):
        line, col = self.line_col(self.pos if pos is None else pos)
        raise ParseError(self.filename, line, col, msg)

    def found(self, pos=None):
        """The token at ``pos`` (after any separators), quoted, for a message."""
        m = _TOKEN.match(self.text, self.pos if pos is None else pos)
        if m.group(1) is not None:
            return quote(m.group(1))
        return "end of file" if m.group(3) is None else quote(m.group(3))

    # -- single values -------------------------------------------------------------------
    def word(self, pos, what):
        """(word, position after it) at ``pos`` (after any separators)."""
        pos = _SKIP.match(self.text, pos).end()
        m = _WORD.match(self.text, pos)
        if m is None:
            self.error(f"expected {what}, found {self.found(pos)}", pos)
        return m.group(), m.end()

    def before_separators(self, pos):
        """The offset where the separators before ``pos`` begin (at most 4096 back): where
        a message about a single value points, just after the token before it."""
        seg = self.text[max(0, pos - 4096):pos]
        return pos - (len(seg) - len(seg.rstrip(_SEPARATORS)))

    def number_token(self, tok, pos, what, integer):
        """The value of the number ``tok`` found at ``pos``."""
        if integer:
            try:
                v = parse_int(tok)
            except ValueError:
                v = None
            if v is None or abs(v) >= INT_RANGE:
                self.error(f"expected an integer for {what}, found {quote(tok)}",
                           self.before_separators(pos))
            return v
        try:
            return float(tok)
        except ValueError:
            try:
                return float(parse_int(tok))
            except (ValueError, OverflowError):
                self.error(f"expected a number for {what}, found {quote(tok)}",
                           self.before_separators(pos))

    def numbers(self, pos, count, what, integer=False):
        """(list of ``count`` numbers, position after them) at ``pos``."""
        text = self.text
        m = _WORD.match(text, pos) if count == 1 else _WORDS[count].match(text, pos)
        if m is not None:
            if count == 1:
                return [self.number_token(m.group(), pos, what, integer)], m.end()
            return ([self.number_token(m.group(i), m.start(i), what, integer)
                     for i in range(1, count + 1)], m.end())
        vals = []                             # fewer words than needed: find the culprit
        for _ in range(count):
            pos = _SKIP.match(text, pos).end()
            m = _WORD.match(text, pos)
            if m is None:
                kind = "an integer" if integer else "a number"
                self.error(f"expected {kind} for {what}, found {self.found(pos)}", pos)
            vals.append(self.number_token(m.group(), pos, what, integer))
            pos = m.end()
        return vals, pos

    def string(self, pos, what):
        """(string, position after it): quoted with \\ escapes, or a bare word."""
        text = self.text
        pos = _SKIP.match(text, pos).end()
        if text.startswith('"', pos):
            m = _STRING.match(text, pos)
            if m is None:
                self.error(f"unterminated string in {what}", pos)
            s = m.group(1)
            return (_ESCAPE.sub(r"\1", s) if "\\" in s else s), m.end()
        return self.word(pos, f"a string for {what}")

    def value(self, ftype, pos, what):
        """(value of a field of type ``ftype``, position after it); ``pos`` is at the
        value's first character.  (Numeric lists go through :meth:`mf_numbers`.)"""
        text = self.text
        if ftype in _SF_COUNT:
            vals, pos = self.numbers(pos, _SF_COUNT[ftype], what, ftype == "SFLong")
            return (vals[0] if len(vals) == 1 else np.array(vals, dtype=np.float64)), pos
        if ftype in ("SFEnum", "MFEnum") and not text.startswith("[", pos):
            return self.word(pos, f"a value for {what}")
        if ftype == "SFBool":
            tok, end = self.word(pos, f"TRUE or FALSE for {what}")
            if tok in ("TRUE", "1"):
                return True, end
            if tok in ("FALSE", "0"):
                return False, end
            self.error(f"expected TRUE or FALSE for {what}, found {quote(tok)}", pos)
        if ftype in ("SFBitMask", "MFBitMask"):
            if not text.startswith("(", pos):
                tok, pos = self.word(pos, f"a value for {what}")
                return {tok}, pos
            flags, pos = self.delimited(pos, what,
                                        lambda p: self.word(p, f"a flag name in {what}"), "|")
            return set(flags), pos
        if ftype == "SFString":
            return self.string(pos, what)
        if ftype in ("MFString", "MFEnum"):
            if not text.startswith("[", pos):
                s, pos = self.string(pos, what)
                return [s], pos
            return self.delimited(pos, what, lambda p: self.string(p, what))
        if ftype == "SFImage":
            return self.image(pos, what)
        self.error(f"{what}: field type {ftype} is not supported", pos)

    def delimited(self, pos, what, read_item, separator=None):
        """(items read by ``read_item`` after the '[' or '(' at ``pos`` up to its closing
        one, position after that); ``separator`` characters between items are skipped."""
        text = self.text
        opening = text[pos]
        close = "]" if opening == "[" else ")"
        start, pos = pos, pos + 1
        out = []
        while True:
            pos = _SKIP.match(text, pos).end()
            c = text[pos:pos + 1]
            if c == close:
                return out, pos + 1
            if c == "":
                self.error(f"unterminated '{opening}' in {what}", start)
            if separator is not None and c == separator:
                pos += 1
                continue
            item, pos = read_item(pos)
            out.append(item)

    # -- numeric lists -------------------------------------------------------------------
    def mf_numbers(self, ftype, pos, node_type, fields, name):
        """Position after the numeric list at ``pos``, stored as ``fields[name]``: an int64
        (MFLong) or float64 array, shaped (n, width) for vectors.  Lists of up to
        SMALL_LIST_CHARS characters are read later, many in one numpy call (see
        :meth:`flush_numbers`); ``fields[name]`` holds their pending record until then."""
        width = _MF_WIDTH[ftype]
        integer = ftype == "MFLong"
        text = self.text
        if not text.startswith("[", pos):     # a single value without brackets
            m = _WORD.match(text, pos) if width == 1 else _WORDS[width].match(text, pos)
            if m is None or text.find("#", pos, m.end()) >= 0:
                vals, pos = self.numbers(pos, width, f"{node_type}.{name}", integer)
                arr = np.array(vals, dtype=np.int64 if integer else np.float64)
                fields[name] = arr.reshape(-1, width) if width > 1 else arr
                return pos
            self.defer((fields, name, pos, m.end(), width, integer, False, pos, node_type,
                        False, False))
            return m.end()
        start = pos
        end = text.find("]", pos + 1)
        has_comments = text.find("#", pos + 1, len(text) if end < 0 else end) >= 0
        if has_comments:                      # a comment may hold ']': skip comments whole
            end = _BRACKET_BODY.match(text, pos + 1).end()
            if not text.startswith("]", end):
                end = -1
        if end < 0:
            self.error(f"unterminated '[' in {node_type}.{name}", start)
        if end - pos - 1 <= SMALL_LIST_CHARS:
            self.defer((fields, name, pos + 1, end, width, integer, True, start, node_type,
                        has_comments, False))
            return end + 1
        what = f"{node_type}.{name}"
        if end - pos - 1 <= LIST_BLOCK_CHARS:
            arr = self.number_block(pos + 1, end, integer, what, has_comments)
        else:
            arr = self.large_number_list(pos + 1, end, integer, what, has_comments)
        fields[name] = self.shaped(arr, width, what, start)
        return end + 1

    def sf_vector(self, ftype, pos, node_type, fields, name):
        """Position after the fixed-size float field (SFVec3f, SFColor, SFRotation, ...) at
        ``pos``, stored as ``fields[name]``: a float64 array; read later with the small
        lists when it is plain numbers without comments."""
        count = _SF_COUNT[ftype]
        m = _WORDS[count].match(self.text, pos)
        if m is None or self.text.find("#", pos, m.end()) >= 0:
            vals, pos = self.numbers(pos, count, f"{node_type}.{name}")
            fields[name] = np.array(vals, dtype=np.float64)
            return pos
        self.defer((fields, name, pos, m.end(), count, False, False, pos, node_type, False,
                    True))
        return m.end()

    def shaped(self, arr, width, what, start):
        if width == 1:
            return arr
        if arr.size % width:
            self.error(f"{what}: {arr.size} numbers is not a multiple of {width}", start)
        return arr.reshape(-1, width)

    def defer(self, record):
        """Keep a small list for :meth:`flush_numbers`.  A record is (fields, name, begin,
        end, width, integer, bracketed, offset of '[', node type, has comments, is a
        single-valued field)."""
        record[0][record[1]] = record
        self.pending.append(record)
        self.pending_chars += record[3] - record[2] + 1
        if self.pending_chars > NUMBER_BLOCK_CHARS:
            self.flush_numbers()

    def flush_numbers(self):
        """Read the pending small numeric lists: those of each number type and width joined
        into one text that numpy reads at once, then cut at the lists' token counts (at
        multiples of the width, so that each list is a slice of one reshaped array); the
        lists of the group bodies read by a template (:meth:`instantiate`), a column per
        template field.  If that fails (hex or octal values, an error), each list is read
        on its own, in file order, so that the first bad token is the one reported."""
        pending = self.pending[:]
        self.pending.clear()
        columns = [(template, template[4][:]) for template in self.pending_templates]
        for template in self.pending_templates:
            template[4].clear()
        self.pending_templates.clear()
        self.pending_chars = 0
        if not pending and not columns:
            return
        groups = {}                           # (integer, width) -> records in file order
        for r in pending:
            key = (r[5], r[4])
            group = groups.get(key)
            if group is None:
                groups[key] = [r]
            else:
                group.append(r)
        if all(self.read_joined(group, integer, width)
               for (integer, width), group in groups.items()) and \
                self.read_columns(columns):
            return
        if columns:                           # the template bodies' lists as records too
            for template, rows in columns:
                pending += self.row_records(template, rows)
            pending.sort(key=_BEGIN)
        for r in pending:
            fields, name, begin, end, width, integer, bracketed, start, node_type, comments, \
                single = r
            what = f"{node_type}.{name}"
            if single:
                value = np.array(self.numbers(begin, width, what)[0], dtype=np.float64)
            else:
                if bracketed:
                    arr = self.number_block(begin, end, integer, what, comments)
                else:
                    vals, _ = self.numbers(begin, width, what, integer)
                    arr = np.array(vals, dtype=np.int64 if integer else np.float64)
                value = self.shaped(arr, width, what, start)
            if fields.get(name) is r:         # not overwritten by a later value
                fields[name] = value

    def read_joined(self, group, integer, width):
        """Read the lists of ``group`` (all of ``width``) in one numpy call and store them;
        False, with none stored, if numpy cannot read them all or a list has a wrong
        length."""
        text = self.text
        if any([r[9] for r in group]):
            pieces = [self.block_text(r[2], r[3], r[9]) for r in group]
        else:
            pieces = [text[r[2]:r[3]] for r in group]
        read = _joined_numbers(pieces, integer, width)
        if read is None:
            return False
        arr, rows, cuts = read
        if width == 1:
            for r, a, b in zip(group, cuts, cuts[1:]):
                fields, name = r[0], r[1]
                if fields.get(name) is r:     # not overwritten by a later value
                    fields[name] = arr[a:b]
            return True
        for r, a, b in zip(group, cuts, cuts[1:]):
            fields, name = r[0], r[1]
            if fields.get(name) is r:         # not overwritten by a later value
                fields[name] = arr[a:b] if r[10] else rows[a // width:b // width]
        return True

    def read_columns(self, columns):
        """Read the lists of the group bodies of the templates ``columns`` ((template, its
        bodies' (part offsets, leaves)) each) into the leaves' fields: the template fields
        read the same way (number type, width, bracketed or a run of so many number words)
        go together, whichever template they belong to, in one numpy call each (a file
        whose bodies differ in their numbers' widths or signs has many templates); False
        when numpy cannot read one or a list has a wrong length (those read before it stay
        stored)."""
        text = self.text
        together = {}                     # how a column is read -> [(column, rows, pieces)]
        for template, rows in columns:
            for column in template[3]:
                leaf, field, j1, w1, j2, w2, width, integer, single, bracketed, _ = column
                pieces = [text[part_at[j1] + w1:part_at[j2] + w2] for part_at, _ in rows]
                # a run of number words is the same words in every body of a template but
                # for their digits: as many numbers in each
                each = None if bracketed else len(pieces[0].encode("ascii", "replace")
                                                  .translate(_TO_SPACES_BYTES).split())
                key = (integer, width, single or width == 1, each)
                together.setdefault(key, []).append((column, rows, pieces))
        for (integer, width, flat_values, each), members in together.items():
            pieces = members[0][2] if len(members) == 1 else \
                [p for _, _, member_pieces in members for p in member_pieces]
            read = _joined_numbers(pieces, integer, width, each)
            if read is None:
                return False
            arr, arr_rows, cuts = read
            if each is not None:
                values = arr.reshape(len(pieces), each) if flat_values else \
                    arr.reshape(len(pieces), each // width, width)
            at = 0                        # the first piece of each member
            for column, rows, member_pieces in members:
                leaf, field = column.leaf, column.field
                if each is not None:
                    for (_, leaves), value in zip(rows, values[at:at + len(rows)]):
                        leaves[leaf].fields[field] = value
                elif flat_values:
                    c = cuts[at:at + len(rows) + 1]
                    for (_, leaves), a, b in zip(rows, c, c[1:]):
                        leaves[leaf].fields[field] = arr[a:b]
                else:
                    c = cuts[at:at + len(rows) + 1]
                    for (_, leaves), a, b in zip(rows, c, c[1:]):
                        leaves[leaf].fields[field] = arr_rows[a // width:b // width]
                at += len(rows)
        return True

    def row_records(self, template, rows):
        """The records (as :meth:`defer` keeps them) of the lists of the group bodies
        ``rows`` of ``template``, each put in its field as defer puts it."""
        records = []
        for leaf, field, j1, w1, j2, w2, width, integer, single, bracketed, node_type in \
                template[3]:
            for part_at, leaves in rows:
                fields = leaves[leaf].fields
                begin = part_at[j1] + w1
                r = fields[field] = (fields, field, begin, part_at[j2] + w2, width, integer,
                                     bracketed, begin - 1 if bracketed else begin, node_type,
                                     False, single)
                records.append(r)
        return records

    def large_number_list(self, begin, end, integer, what, has_comments):
        """The numbers of text[begin:end], cut into blocks at line ends (or, in a list on
        one line without comments, at separators); counted first, so that the result is
        allocated once and only one block's copies exist besides it."""
        text = self.text
        blocks, b = [], begin
        while b < end:
            e = b + LIST_BLOCK_CHARS
            if e >= end:
                e = end
            else:
                nl = text.find("\n", e, end)
                if nl >= 0:
                    e = nl
                elif has_comments:
                    e = end
                else:
                    m = _SEPARATOR.search(text, e, end)
                    e = end if m is None else m.start()
            blocks.append((b, e))
            b = e
        counts = []
        for b, e in blocks:
            s = self.block_text(b, e, has_comments)
            if not s.isascii():               # a character numpy cannot read: an error
                self.number_block(b, e, integer, what, has_comments)
            counts.append(_count_tokens(s.encode("ascii")))
        out = np.empty(sum(counts), np.int64 if integer else np.float64)
        at = 0
        for (b, e), n in zip(blocks, counts):
            out[at:at + n] = self.number_block(b, e, integer, what, has_comments, n)
            at += n
        return out

    def block_text(self, begin, end, has_comments):
        s = self.text[begin:end]
        if has_comments and "#" in s:         # blanked, so that offsets stay right
            s = _COMMENT.sub(lambda m: " " * len(m.group()), s)
        return s

    def number_block(self, begin, end, integer, what, has_comments, count=None):
        """The numbers of text[begin:end] (at most NUMBER_BLOCK_CHARS characters; ``count``
        tokens if known) as an int64 or float64 array.  numpy reads them, told how many, so
        that it raises at a bad token, except at the last one, checked here; lists numpy
        cannot read (hex, octal, errors) are read token by token."""
        s = self.block_text(begin, end, has_comments)
        if s.isascii():
            flat = s.encode("ascii").translate(_TO_SPACES_BYTES)
            if count is None and len(flat) < 4096:
                tokens = flat.split()
                count, last = len(tokens), (tokens[-1] if tokens else b"")
            else:
                if count is None:
                    count = _count_tokens(flat)
                stripped = flat.rstrip(b" ")
                last = stripped[stripped.rfind(b" ") + 1:]
            if count == 0:
                return np.zeros(0, np.int64 if integer else np.float64)
            if integer and _INT_BYTES.fullmatch(last) and not _lone_sign(flat):
                try:
                    arr = np.fromstring(flat, np.int64, count=count, sep=" ")
                except ValueError:
                    arr = None
                if arr is not None and arr.max() < INT_RANGE and arr.min() > -INT_RANGE:
                    return arr
            if _FLOAT_BYTES.fullmatch(last):
                try:
                    arr = _floats(flat, count)
                except ValueError:
                    arr = None
                if arr is not None and not integer:
                    return arr
                # floats in an integer list: only whole numbers in range pass
                if arr is not None and np.isfinite(arr).all() and (arr == np.round(arr)).all() \
                        and (np.abs(arr) < INT_RANGE).all():
                    return arr.astype(np.int64)
        convert = _to_list_int if integer else _to_float
        vals = []
        for m in _LIST_ITEM.finditer(s):
            v = convert(m.group())
            if v is None:
                kind = "an integer" if integer else "a number"
                self.error(f"expected {kind} for {what}, found {quote(m.group())}",
                           begin + m.start())
            vals.append(v)
        return np.array(vals, np.int64 if integer else np.float64)

    # -- images --------------------------------------------------------------------------
    def image(self, pos, what):
        """SFImage: width, height, components, then width x height pixels, checked against
        the pixels the text really holds before anything is allocated."""
        (w, h, nc), pos = self.numbers(pos, 3, what, True)
        if w < 0 or h < 0 or not (0 <= nc <= 4):
            self.error(f"{what}: bad image size {w} {h} {nc}", pos)
        n = w * h
        text = self.text
        if n > (len(text) - pos) // 2 + 1:    # each pixel needs a digit and a separator
            self.error(f"{what}: the image declares {w} x {h} pixels, more than the rest of "
                       "the file can hold", pos)
        run_end = _PIXEL_RUN.match(text, pos).end()
        if run_end - pos <= 64 * n + 4096:    # the run of integers is about the image
            tokens = _PIXELS.findall(text, pos, run_end)
        else:
            tokens = None
        if tokens is None or len(tokens) > n:  # more integers follow: take the first n
            tokens, limit, run_end = [], run_end, pos
            for m in itertools.islice(_PIXELS.finditer(text, pos, limit), n):
                tokens.append(m.group(1))
                run_end = m.end()
        if len(tokens) < n:
            at = _SKIP.match(text, run_end).end()
            self.error(f"{what}: expected pixel {len(tokens) + 1} of {n} (an integer of at "
                       f"most 32 bits), found {self.found(at)}", at)
        try:
            vals = np.fromiter(map(int, tokens, itertools.repeat(0)), np.int64, count=n)
        except ValueError:                    # octal pixels (a leading 0)
            vals = np.array([parse_int(t) for t in tokens], np.int64)
        bad = np.flatnonzero((vals < -INT_RANGE) | (vals >= 2 * INT_RANGE))
        if bad.size:
            at = pos
            for _ in range(int(bad[0]) + 1):
                at = _PIXELS.match(text, at).end()
            self.error(f"{what}: pixel {int(bad[0]) + 1} is {quote(tokens[bad[0]])}, beyond "
                       "32 bits", at - len(tokens[bad[0]]))
        return (w, h, nc, vals), run_end

    # -- skipping ------------------------------------------------------------------------
    def skip_value(self, pos):
        """Position after the value of an unknown field at ``pos``: a bracketed list, a
        string, a parenthesised mask, or a word followed by any further numbers."""
        text = self.text
        c = text[pos:pos + 1]
        if c in ("[", "("):
            end = (_BRACKET_BODY if c == "[" else _PAREN_BODY).match(text, pos + 1).end()
            if not text.startswith("]" if c == "[" else ")", end):
                self.error(f"unterminated '{c}'", pos)
            return end + 1
        if c == '"':
            return self.string(pos, "a value")[1]
        tok, end = self.word(pos, "a value")
        if _to_float(tok) is None:
            return end
        return _NUMBERS_AFTER.match(text, end).end()

    def skip_node_body(self, pos, open_pos, type_name):
        """Position after the '}' closing the node whose '{' is at ``open_pos``."""
        text, depth = self.text, 1
        while True:
            pos = _TO_BRACE.match(text, pos).end()
            c = text[pos:pos + 1]
            if c == "{":
                depth += 1
            elif c == "}":
                depth -= 1
                if depth == 0:
                    return pos + 1
            else:                             # the end, or a string never closed
                self.error(f"unexpected end of file in {quote(type_name)}: its '{{' here is "
                           "never closed", open_pos)
            pos += 1

    def field_declarations(self, pos):
        """({name: type}, position after) of ``fields [ SFFloat width, MFColor c ]``."""
        pos = _SKIP.match(self.text, pos).end()
        if not self.text.startswith("[", pos):
            self.error(f"expected '[' after fields, found {self.found(pos)}", pos)

        def pair(p):
            ftype, p = self.word(p, "a field type")
            name, p = self.word(p, "a field name")
            return (name, ftype if ftype in _ALL_TYPES else "unknown"), p
        pairs, pos = self.delimited(pos, "field declarations", pair)
        return dict(pairs), pos

    # -- the tree ------------------------------------------------------------------------
    def parse(self):
        try:
            root = self.parse_tree()
            self.flush_numbers()
        except ParseError:
            self.flush_numbers()              # an error in an earlier list comes first
            raise
        return root

    def parse_tree(self):
        text, src, log, defs = self.text, self.source, self.log, self.defs
        token, word_at, def_node, find = _TOKEN.match, _WORD.match, _DEF_NODE.match, text.find
        pend, mf_width, sf_count = self.pending.append, _MF_WIDTH.get, _SF_COUNT.get
        words = {n: _WORDS[n].match for n in _WORDS}
        words[1] = word_at
        root = Root("Separator", source=src, offset=0)
        # the census (see Root): nodes in the tree, its shapes, and whether it still holds
        census_nodes, census_shapes, census_ok = 1, [], True
        census_role, census_groups = _CENSUS_ROLE.get, _CENSUS_GROUPS
        template_groups = _TEMPLATE_GROUPS
        # the open nodes below the current one: (node, field table, offset of its '{',
        # DEF name, offset of its body)
        stack = []
        node, table, open_pos, def_name, body_at = root, None, 0, None, -1
        pos = self.pos
        while True:
            m = token(text, pos)
            tok, brace, c = m.groups()
            if tok is None:
                if c == "}":
                    if not stack:
                        self.error("unexpected '}' outside any node", m.start(3))
                    if def_name is not None:
                        defs[def_name] = node
                    node, table, open_pos, def_name, body_at = stack.pop()
                    pos = m.end()
                    continue
                if c is None:
                    if stack:
                        self.error(f"unexpected end of file in {quote(node.type)}: its '{{' "
                                   "is here", open_pos)
                    if census_ok and not self.self_described:
                        root.census = (census_nodes, census_shapes)
                    return root
                what = f"a field or child of {quote(node.type)}" if stack else "a node"
                self.error(f"expected {what}, found {quote(c)}", m.start(3))
            pos = m.end()
            name = None
            if brace is None:
                if table is not None:
                    ftype = table.get(tok)
                    if ftype is not None:
                        # the common numeric values, deferred here as mf_numbers and
                        # sf_vector defer them (the others are read by those)
                        record = None
                        width = mf_width(ftype)
                        if width is not None:
                            if text.startswith("[", pos):
                                end = find("]", pos + 1)
                                if 0 <= end - pos - 1 <= SMALL_LIST_CHARS and \
                                        find("#", pos + 1, end) < 0:
                                    record = (node.fields, tok, pos + 1, end, width,
                                              ftype == "MFLong", True, pos, node.type, False,
                                              False)
                                    after = end + 1
                            else:
                                w = words[width](text, pos)
                                if w is not None and find("#", pos, w.end()) < 0:
                                    after = w.end()
                                    record = (node.fields, tok, pos, after, width,
                                              ftype == "MFLong", False, pos, node.type, False,
                                              False)
                        elif ftype in _SF_VECTOR:
                            count = sf_count(ftype)
                            w = words[count](text, pos)
                            if w is not None and find("#", pos, w.end()) < 0:
                                after = w.end()
                                record = (node.fields, tok, pos, after, count, False, False,
                                          pos, node.type, False, True)
                        if record is not None:
                            node.fields[tok] = record
                            pend(record)
                            self.pending_chars += record[3] - record[2] + 1
                            if self.pending_chars > NUMBER_BLOCK_CHARS:
                                self.flush_numbers()
                            pos = after
                            continue
                        if ftype in _MF_WIDTH:
                            pos = self.mf_numbers(ftype, pos, node.type, node.fields, tok)
                            continue
                        if ftype in _SF_VECTOR:
                            pos = self.sf_vector(ftype, pos, node.type, node.fields, tok)
                            continue
                        if ftype == "SFEnum" or ftype == "SFFloat":
                            w = word_at(text, pos)
                            if w is not None:   # the common case, read here
                                try:
                                    node.fields[tok] = (w.group() if ftype == "SFEnum"
                                                        else float(w.group()))
                                    pos = w.end()
                                    continue
                                except ValueError:
                                    pass        # not a plain float: read below
                        if ftype == "unknown":
                            pos = self.skip_value(pos)
                        else:
                            node.fields[tok], pos = self.value(ftype, pos,
                                                               f"{node.type}.{tok}")
                        continue
                if tok == "USE":
                    ref, pos = self.word(pos, "a name after USE")
                    target = defs.get(ref)
                    if target is None:
                        self.error(f"USE of unknown name {quote(ref)}", m.start(1))
                    node.children.append(target)
                    census_ok = False
                    continue
                if tok == "DEF":
                    start = m.start(1)
                    d = def_node(text, pos)
                    if d is not None:           # the common case: name, type and brace
                        name, tok = d.groups()
                        pos = d.end()
                    else:
                        name, pos = self.word(pos, "a name after DEF")
                        m = token(text, pos)
                        tok = m.group(1)
                        if tok is None:
                            self.error(f"expected a node type after DEF {quote(name)}, "
                                       f"found {self.found(pos)}", m.end())
                        pos = m.end()
                        if m.group(2) is None:
                            self.error(f"expected '{{' after {quote(tok)}, found "
                                       f"{self.found(pos)}", pos)
                elif not stack:
                    self.error(f"expected '{{' after {quote(tok)}, found {self.found(pos)}", pos)
                elif tok == "fields" and m.start() == body_at:
                    declared, pos = self.field_declarations(pos)
                    table = self.declared_table(node, table, declared)
                    continue
                else:
                    log.warn(("field", node.type, tok), f"{self.where(m.start(1))}: unknown field "
                             f"{quote(node.type + '.' + tok)} skipped")
                    pos = self.skip_value(pos)
                    continue
            else:
                start = m.start(1)
            brace_at = pos - 1
            child = Node(tok, None, None, 0, "", "", src, start)
            child_table = NODE_FIELDS.get(tok)
            if child_table is None:
                # an extension node: self-described by a `fields [...]` list, or skipped
                after = _SKIP.match(text, pos).end()
                w = _WORD.match(text, after)
                if w is not None and w.group() == "fields":
                    declared, pos = self.field_declarations(w.end())
                    child_table = self.declared_table(child, None, declared)
                else:
                    log.warn(("node", tok), f"{self.where(start)}: unknown node {quote(tok)} "
                             "skipped")
                    pos = self.skip_node_body(pos, brace_at, tok)
                    if name is not None:
                        defs[name] = child
                    continue
            node.children.append(child)
            census_nodes += 1
            role = census_role(tok)
            if role == 1:
                census_shapes.append(child)
            if role == 2 or node.type not in census_groups:
                census_ok = False
            if tok in template_groups:
                end, leaves, drops = self.simple_group(child, pos, census_shapes)
                if end >= 0:                    # a group of simple leaves, read whole
                    census_nodes += leaves
                    census_ok = census_ok and not drops
                    if name is not None:
                        defs[name] = child
                    pos = end
                    continue
            stack.append((node, table, open_pos, def_name, body_at))
            node, table, open_pos, def_name, body_at = child, child_table, brace_at, name, pos

    # -- groups of simple leaves, read by template --------------------------------------
    def read_leaf(self, node_type, table, pos, limit):
        """(position after the '}' closing the body at ``pos``, its field assignments in
        order) of a node of ``node_type`` (a standard type without children) whose body,
        ending before ``limit``, is simple: known fields with plain values (bracketed numeric
        lists of at most SMALL_LIST_CHARS characters, numbers, enums, booleans, strings
        quoted without escapes or spaces), no child, comment or mask.  An assignment is
        (name, record) for a numeric value deferred as parse_tree defers it, or (name, None,
        value, offset of its word, field type) for a value read here.  None when the body is
        not simple: parse_tree then reads it token by token (and reports what this leaves
        alone)."""
        text = self.text
        end = text.find("}", pos, limit)
        if end < 0 or _NOT_LEAF.search(text, pos, end) is not None:
            return None
        assignments, at, strings = [], pos, 0
        for m in _LEAF_FIELD.finditer(text, pos, end):
            if m.start() != at:
                return None
            at = m.end()
            name = m.group(1)
            ftype = table.get(name)
            if ftype is None:
                return None
            width = _MF_WIDTH.get(ftype)
            begin = m.start(2)
            if begin >= 0:                    # a bracketed list
                if width is None or m.end(2) - begin > SMALL_LIST_CHARS:
                    return None
                assignments.append((name, (None, name, begin, m.end(2), width, ftype == "MFLong",
                                           True, begin - 1, node_type, False, False)))
                continue
            begin, after = m.span(3)
            single = width is None
            if single:
                width = _SF_COUNT[ftype] if ftype in _SF_VECTOR else 1
            if width == 1:
                if m.end(4) != after:         # more words than the field takes
                    return None
            else:
                w = _WORDS[width].match(text, begin)
                if w is None or w.end() != after:
                    return None
            if single and ftype not in _SF_VECTOR:
                word = m.group(4)
                if ftype == "SFEnum":
                    value = word
                elif ftype == "SFFloat":
                    try:
                        value = float(word)
                    except ValueError:
                        return None
                elif ftype == "SFBool" and word in _BOOL_WORDS:
                    value = _BOOL_WORDS[word]
                elif ftype == "SFString" and _SIMPLE_STRING.fullmatch(word):
                    value = word[1:-1]
                    strings += 1
                else:
                    return None
                assignments.append((name, None, value, begin, ftype))
                continue
            assignments.append((name, (None, name, begin, after, width, ftype == "MFLong", False,
                                       begin, node_type, False, single)))
        if _SKIP.match(text, at).end() != end:
            return None
        if text.count('"', pos, end) != 2 * strings:     # a quote in another field
            return None
        return end + 1, assignments

    def simple_group(self, group, pos, shapes):
        """Position after the '}' closing ``group`` (a Separator, Group or
        TransformSeparator whose '{' ends at ``pos``) when its body is only simple leaves
        (see :meth:`read_leaf`), each perhaps DEF'd, read by a template: the body is cut at
        its list brackets, and bodies equal but for their digits and list contents (the
        shapes an exporter writes) share one template, so that a group costs a few calls
        whatever its fields.  The leaves become ``group.children``, their shapes go to
        ``shapes``, their numbers are deferred as parse_tree defers them.  Else -1, nothing
        stored: parse_tree reads the group token by token.  Returns (position, leaves,
        whether a leaf drops the census).

        The templates used last are tried first, each by its needles (see
        :meth:`template_cuts`), so that a body of the shapes an exporter repeats is cut and
        checked by a few C-level comparisons."""
        misses = self.template_misses
        if misses > TEMPLATE_MISSES and misses > self.template_hits:
            return -1, 0, False               # a file whose groups seldom repeat
        self.template_misses += 1             # until read by a template
        text, recent = self.text, self.recent_templates
        limit = pos + GROUP_BODY_CHARS
        if recent and self.ascii:
            for i, (group_type, needles, runs, template) in enumerate(recent):
                if group_type != group.type:
                    continue
                part_at = self.template_cuts(needles, runs, pos)
                if part_at is None:
                    continue
                if i:                         # most recently used first
                    recent.insert(0, recent.pop(i))
                read = self.instantiate(template, group, part_at, part_at[-1], shapes)
                if read[0] >= 0:
                    self.template_misses -= 1
                    self.template_hits += 1
                return read
        m = _SIMPLE_GROUP.match(text, pos, limit)
        if m is None:
            return -1, 0, False
        close = m.end() - 1
        body = text[pos:close]
        if "#" in body:                       # a comment in a list
            return -1, 0, False
        parts = (_LIST_AND_RUN_CUT if self.cut_runs else _LIST_CUT).split(body)
        cuts = parts[1::2]
        if cuts and max(map(len, cuts)) > SMALL_LIST_CHARS + 2:
            return -1, 0, False
        # each cut a list (None) or a run of so many number words, which the key holds
        runs = tuple(None if cut.startswith("[") else len(cut.replace(",", " ").split())
                     for cut in cuts)
        if runs and max(run or 0 for run in runs) > MAX_RUN_WORDS:
            parts = _LIST_CUT.split(body)
            runs = (None,) * (len(parts) // 2)
        key = (group.type, "[]".join(parts[0::2]).encode("utf-8", "surrogatepass")
               .translate(_DIGITS_TO_ZERO), runs)
        part_at = list(itertools.accumulate(map(len, parts), initial=pos))
        template = self.templates.get(key, False)
        if template is False:
            if len(self.templates) >= TEMPLATE_KEYS:
                return -1, 0, False
            template = self.templates[key] = self.group_template(pos, close, parts, part_at,
                                                                 runs)
            if template is None:
                return -1, 0, False
            needles = [part.encode("ascii", "replace").translate(_DIGITS_TO_ZERO)
                       + (b"[" if run is None else b"") for part, run in zip(parts[0::2], runs)]
            needles.append(parts[-1].encode("ascii", "replace").translate(_DIGITS_TO_ZERO)
                           + b"}")
            recent.insert(0, (group.type, needles, [None if run is None else _run_of(run)
                                                    for run in runs], template))
            del recent[RECENT_TEMPLATES:]
            if len(self.templates) >= RUN_CUTS_AFTER:
                self.cut_runs = True
            return self.instantiate(template, group, part_at, close, shapes)
        if template is None:
            return -1, 0, False
        read = self.instantiate(template, group, part_at, close, shapes)
        if read[0] >= 0:
            self.template_misses -= 1
            self.template_hits += 1
        return read

    def template_cuts(self, needles, runs, pos):
        """The part offsets (as :meth:`simple_group` cuts a body, the last: its closing
        '}') of the group body at ``pos`` when its key is that of the template whose
        ``needles`` and ``runs`` are given, else None.  A needle is a part outside the cuts,
        its digits as '0', and the bracket or brace after it (nothing before a run); the
        body's text, its digits as '0', is read from a window of the (ASCII) text translated
        once per ZERO_WINDOW_CHARS, so that each needle is one comparison, each list a
        search for its ']', each run of number words (``runs``: None for a list, else a
        run of as many words as the template's, see _run_of) one match."""
        text, find = self.text, self.text.find
        z, base = self.zeroed, self.zeroed_at
        # a new window where this body may run past the current one (unless it ends the text)
        if pos < base or pos + GROUP_BODY_CHARS > base + len(z) < len(text):
            base = self.zeroed_at = pos
            z = self.zeroed = text[pos:pos + ZERO_WINDOW_CHARS].encode("ascii") \
                .translate(_DIGITS_TO_ZERO)
        part_at, at, last = [pos], pos, len(needles) - 1
        for k, needle in enumerate(needles):
            if not z.startswith(needle, at - base):
                return None
            at += len(needle)
            if k == last:
                if at - pos > GROUP_BODY_CHARS:
                    return None
                part_at.append(at - 1)
                return part_at
            run = runs[k]
            if run is not None:
                m = run.match(text, at, at + SMALL_LIST_CHARS)
                if m is None:
                    return None
                part_at.append(at)
                at = m.end()
                part_at.append(at)
                continue
            end = find("]", at, at + SMALL_LIST_CHARS + 1)
            if end < 0 or find("#", at, end) >= 0:
                return None
            part_at.append(at - 1)
            part_at.append(end + 1)
            at = end + 1

    def group_template(self, pos, close, parts, part_at, runs):
        """The template of the group body text[pos:close], cut into ``parts`` (see
        :meth:`simple_group`; ``runs``: each cut a list, None, or a run of number words),
        or None when it is not a run of simple leaves each giving a field at most once: (per
        leaf its type, where its first token and its type word stand, its DEF name, its
        fields with their constants, its words with digits; the indices of the shape leaves;
        whether a leaf drops the census; its numeric lists and runs of number words as
        _Column; the bodies read by it whose columns are pending), every position as (part,
        offset in the part) and every word with a digit read from the text of each body.  A
        run cut out of the body is a field's whole value, read from the whole part (its
        width differs from body to body); anything else inside one makes no template."""
        text = self.text

        def ref(offset):                      # (part, offset in it) of a character
            j = bisect.bisect_right(part_at, offset) - 1
            return j, offset - part_at[j]

        def in_run(j):
            return j % 2 == 1 and runs[j // 2] is not None

        def fixed(offset):                    # ref of a character outside the runs
            j, w = ref(offset)
            if in_run(j):
                raise _Untemplated
            return j, w

        def word(offset, value, whole_run=True):
            """A constant, or where each body holds it: (part, offset, length), the length
            None for a run part, read whole."""
            tok = (_SIMPLE_STRING if text.startswith('"', offset) else _WORD) \
                .match(text, offset).group()
            j, w = ref(offset)
            if in_run(j):
                if not (whole_run and w == 0 and offset + len(tok) == part_at[j + 1]):
                    raise _Untemplated
                return None, (j, 0, None)
            return (value, None) if _DIGIT.search(tok) is None else (None, (j, w, len(tok)))
        try:
            return self._group_template(pos, close, ref, in_run, fixed, word, part_at)
        except _Untemplated:
            return None

    def _group_template(self, pos, close, ref, in_run, fixed, word, part_at):
        """:meth:`group_template` given its position helpers."""
        text = self.text
        leaves, columns, at = [], [], pos
        while True:
            m = _TOKEN.match(text, at)
            tok, brace, c = m.groups()
            if tok is None:
                if c == "}" and m.start(3) == close:
                    break
                return None
            start, at, name = m.start(1), m.end(), None
            if brace is None and tok == "USE":   # a shared node: found by its name per body
                w = _WORD.match(text, _SKIP.match(text, at).end())
                if w is None:
                    return None
                leaves.append((None, fixed(start), None, word(w.start(), w.group(),
                                                              whole_run=False), None, None))
                at = w.end()
                continue
            if brace is None:
                d = _DEF_NODE.match(text, at) if tok == "DEF" else None
                if d is None:
                    return None
                name = word(d.start(1), d.group(1), whole_run=False)
                tok, at = d.group(2), d.end()
                type_at = d.start(2)
            else:
                type_at = start
            table = _LEAF_TABLES.get(tok)
            read = None if table is None else self.read_leaf(tok, table, at, close)
            if read is None:
                return None
            at, assignments = read
            base, words = {}, []
            for a in assignments:
                if a[0] in base:              # a field given twice: read token by token
                    return None
                if a[1] is not None:          # a deferred number record: a column
                    r = a[1]
                    if r[6]:                  # a bracketed list: between the brackets
                        j = ref(r[7])[0]
                        columns.append(_Column(len(leaves), a[0], j, 1, j + 1, -1, r[4], r[5],
                                               False, True, tok))
                    else:                     # a run of numbers: its first to last character
                        (j1, w1), (j2, w2) = ref(r[2]), ref(r[3] - 1)
                        if in_run(j1):        # cut out: the whole part
                            if not (j2 == j1 and w1 == 0 and r[3] == part_at[j1 + 1]):
                                return None
                            columns.append(_Column(len(leaves), a[0], j1, 0, j1 + 1, 0, r[4],
                                                   r[5], r[10], False, tok))
                        elif in_run(j2):
                            return None
                        else:
                            columns.append(_Column(len(leaves), a[0], j1, w1, j2, w2 + 1,
                                                   r[4], r[5], r[10], False, tok))
                    base[a[0]] = None
                    continue
                value, read_at = word(a[3], a[2])
                base[a[0]] = value
                if read_at is not None:
                    words.append((_OP_READ[a[4]], a[0]) + read_at)
            leaves.append((tok, fixed(start), fixed(type_at) if _DIGIT.search(tok) else None,
                           name, base, words))
        uses = any(leaf[0] is None for leaf in leaves)
        if uses and any(leaf[3] is not None for leaf in leaves if leaf[0] is not None):
            return None                       # (a USE of a name the body DEFs: in order)
        # a USE drops the census, as token by token
        roles = [2 if leaf[0] is None else _CENSUS_ROLE.get(leaf[0]) for leaf in leaves]
        return (leaves, [i for i, role in enumerate(roles) if role == 1],
                any(role == 2 for role in roles), columns, [])

    def instantiate(self, template, group, part_at, close, shapes):
        """:meth:`simple_group` for a body whose template is known, cut into parts starting
        at ``part_at`` (the last: the offset of its closing '}', ``close``): the leaves'
        fields start as a copy of the template's (its constants in their places), then the
        words of this body fill them; its numeric lists are read with the template's other
        bodies, a column per field (:meth:`read_columns`)."""
        text, src = self.text, self.source
        leaves, shape_indices, drops_census, _, rows = template
        children, named = [], []
        for node_type, (j, w), type_ref, name, base, words in leaves:
            if node_type is None:             # USE: the node the name stands for so far
                value, read_at = name
                if read_at is not None:
                    at = part_at[read_at[0]] + read_at[1]
                    value = text[at:at + read_at[2]]
                target = self.defs.get(value)
                if target is None:            # (token by token says so)
                    return -1, 0, False
                children.append(target)
                continue
            if type_ref is not None and not text.startswith(node_type, part_at[type_ref[0]] +
                                                            type_ref[1]):
                return -1, 0, False
            fields = base.copy()
            for kind, field, jw, ww, length in words:
                at = part_at[jw] + ww
                tok = text[at:at + length] if length is not None else text[at:part_at[jw + 1]]
                if kind == _OP_ENUM:
                    fields[field] = tok
                elif kind == _OP_STRING:
                    fields[field] = tok[1:-1]
                elif kind == _OP_FLOAT:
                    try:
                        fields[field] = float(tok)
                    except ValueError:
                        return -1, 0, False
                elif tok in _BOOL_WORDS:
                    fields[field] = _BOOL_WORDS[tok]
                else:
                    return -1, 0, False
            child = _leaf_node(node_type, fields, src, part_at[j] + w)
            children.append(child)
            if name is not None:
                value, read_at = name
                if read_at is not None:
                    at = part_at[read_at[0]] + read_at[1]
                    value = text[at:at + read_at[2]]
                named.append((value, child))
        group.children = children
        for i in shape_indices:
            shapes.append(children[i])
        if named:
            defs = self.defs
            for name, child in named:
                defs[name] = child
        # deferred with the template's other bodies, the block's size (the body's, a bound
        # of its lists') checked once for the group
        if not rows:
            self.pending_templates.append(template)
        rows.append((part_at, children))
        self.pending_chars += close - part_at[0]
        if self.pending_chars > NUMBER_BLOCK_CHARS:
            self.flush_numbers()
        return close + 1, len(children), drops_census

    # -- extension nodes ---------------------------------------------------------------
    def declared_table(self, node, table, declared):
        """The field table of ``node`` given its declarations: a standard node's fields keep
        their standard types; ``isA`` is a list of type names unless declared otherwise."""
        if node.type not in NODE_FIELDS:
            self.self_described.append(node)
        merged = dict(declared)
        merged.update(NODE_FIELDS.get(node.type, table) or {})
        merged.setdefault("isA", "MFString")
        return merged

    def resolve_is_a(self):
        """Extension nodes naming a standard type in ``isA`` act as that type."""
        for n in self.self_described:
            names = n.fields.get("isA", [])
            if isinstance(names, str):
                names = [names]
            elif not isinstance(names, list):
                names = []
            known = [t for t in names if t in NODE_FIELDS]
            if known:
                n.is_a = known[0]
            else:
                self.log.warn(("node", n.type), f"{n.filename}:{n.line}: node {quote(n.type)} "
                              "(self-described) has no known isA type; ignored")


def parse_text(text, filename, log):
    """Parse VRML 1.0 text (header included): the root Node (a Separator of the roots).

    A byte order mark before the header is allowed.  Lines end at '\\n' (the loaders turn
    CR LF and lone CR into it; a lone CR left in the text is whitespace).  Characters that
    are not whitespace or punctuation, NUL and U+FFFD (an undecodable byte) included, are
    parts of words: an unknown node or field, or an error naming the token, escaped."""
    begin = 1 if text.startswith("\ufeff") else 0
    if not text.startswith("#VRML V1.0", _HEADER_INDENT.match(text, begin).end()):
        m = _HEADER_VERSION.match(text, begin)
        found = (f"header '#VRML V1.0 ascii' expected, found version {printable(m.group(1), 20)}"
                 if m else "it lacks the '#VRML V1.0 ascii' header")
        raise ParseError(filename, 1, 1, f"not a VRML 1.0 file ({found})")
    p = Parser(text, filename, log)
    nl = text.find("\n")
    p.pos = len(text) if nl < 0 else nl
    with collector.paused():              # see scene/collector.py
        root = p.parse()
        p.resolve_is_a()
    return root
