"""Fuzzing the VRML 1.0 loader: mutation operators for real worlds, and the checks of what a
load of a mutated world returns.

One home for the long-run fuzzer (``benchmarks/fuzz.py``: many cases, each in a forked
child under a time limit and a memory cap) and the bounded fuzz test of the suite
(``tests/test_fuzz_worlds.py``: a few hundred cases in the test process), so that both
mutate the same way and judge results by the same rules (:func:`scene_problems`,
:func:`message_problems`).

An operator maps ``(data, rng, context)`` to ``(data, description)``.  ``data`` is a file's
bytes; ``rng`` is anything with the methods of :class:`random.Random` used here
(``random``, ``randrange``, ``choice``, ``choices``): a seeded ``random.Random`` in the
fuzzer, so that a case is reproducible from its seed, and hypothesis' ``st.randoms()`` in
the test, so that hypothesis drives (and can replay) every choice.  ``context`` names the
files that hostile snippets may point inlines and textures at (:class:`Context`).  The
description is one short line for failure reports.

Operators flagged ``in_process`` make inputs that are safe to load in the test process under
its guards (a time alarm, an address-space cap): their cost to a loader grows with the
input's size, or fails fast.  The others need the fuzzer's child process: exponential
DEF/USE doubling, reads of devices and FIFOs, gzip bombs and corrupt gzip streams (the text
API of the test has no gzip layer)."""
import gzip
import re
import zlib
from dataclasses import dataclass
from typing import Callable

import numpy as np

#: largest case the operators grow a file to (duplications stop there)
MAX_CASE_BYTES = 8 << 20
#: largest magnitude the renderer's float32 buffers hold
FLOAT32_MAX = float(np.finfo(np.float32).max)
#: longest error or warning line a loader may give (a path and a few quoted tokens)
MESSAGE_CHARS = 1000

NODE_NAMES = (
    b"AsciiText", b"Cone", b"Coordinate3", b"Cube", b"Cylinder", b"DirectionalLight",
    b"FontStyle", b"Group", b"IndexedFaceSet", b"IndexedLineSet", b"Info", b"LOD",
    b"Material", b"MaterialBinding", b"MatrixTransform", b"Normal", b"NormalBinding",
    b"OrthographicCamera", b"PerspectiveCamera", b"PointLight", b"PointSet", b"Rotation",
    b"Scale", b"Separator", b"ShapeHints", b"Sphere", b"SpotLight", b"Switch", b"Texture2",
    b"Texture2Transform", b"TextureCoordinate2", b"TextureCoordinateBinding", b"Transform",
    b"TransformSeparator", b"Translation", b"WWWAnchor", b"WWWInline", b"NoSuchNode")

#: replacements for a number: out of range for float32/float64/int32/int64, not finite,
#: hexadecimal, denormal, malformed, and a 5000-digit integer
INTERESTING_NUMBERS = (
    b"0", b"-0", b"-1", b"-2", b"1e-320", b"5e-324", b"1e38", b"1e39", b"-1e39", b"1e308",
    b"1e400", b"-1e400", b"nan", b"NaN", b"-nan", b"inf", b"-inf", b"Infinity",
    b"2147483647", b"2147483648", b"-2147483649", b"4294967296", b"9223372036854775808",
    b"99999999999999999999", b"0x7fffffff", b"0xFFFFFFFFFFFFFFFF", b"0x", b"1.", b".5e",
    b"1e", b"--1", b"+-1", b"0.0.0", b"1" + b"0" * 5000)

#: bytes that mean something to a tokenizer or a terminal
INTERESTING_BYTES = b"\x00\x07\x08\x1b\r\n\t\x7f\xff\xfe{}[]\",#\\-.0e"

NUMBER = re.compile(rb"(?<![\w.])(?:0[xX][0-9a-fA-F]+|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
                    rb"(?![\w.])")
WORD = re.compile(rb"(?<![\w\-+.])[A-Za-z_][\w\-]*")
NODE = re.compile(rb"\b(?:" + b"|".join(NODE_NAMES) + rb")\b(?=\s*\{)")
BRACKET = re.compile(rb"[{}\[\]]")
DEF_NAME = re.compile(rb"\bDEF\s+([^\s{}\[\]\"#,\\]+)")
GROUP_OPEN = re.compile(rb"\b(?:Separator|Group|TransformSeparator|Switch|LOD|WWWAnchor)"
                        rb"\s*\{")


@dataclass(frozen=True)
class Context:
    """Names hostile snippets may use ("" where the caller has none).

    own_name: the name of the case file itself, relative to its folder (an inline of it is
    a cycle); fifo, symlink_loop, directory: absolute paths of special files the fuzzer
    made (a FIFO, a symlink pointing at itself through another, a folder); gzip_bomb: an
    absolute path of a small .wrl.gz that inflates to a gigabyte."""
    own_name: str = ""
    fifo: str = ""
    symlink_loop: str = ""
    directory: str = ""
    gzip_bomb: str = ""


@dataclass(frozen=True)
class Operator:
    name: str
    apply: Callable
    in_process: bool
    #: relative chance of being drawn: exponential doubling is rare (on a loader without a
    #: triangle budget each such case runs to the time limit), hostile snippets frequent
    #: (each draws one of many)
    weight: float = 1.0


def _show(data, limit=24):
    """A short printable form of a byte string, for descriptions."""
    text = repr(bytes(data[:limit]))[2:-1]
    return text + ("..." if len(data) > limit else "")


def _span_length(rng, size):
    """Mostly short spans, sometimes a large part of the file."""
    if size <= 1:
        return 1
    if rng.random() < 0.85:
        return rng.randrange(1, min(size, 64) + 1)
    return rng.randrange(1, max(2, size // 4) + 1)


def _pick(pattern, data, rng):
    """A match of ``pattern`` at or after a random offset (wrapping to the start), or None."""
    start = rng.randrange(len(data) + 1)
    return pattern.search(data, start) or pattern.search(data)


def _group_position(data, rng):
    """An offset where a node may stand: just inside a group's ``{``, or the end of the
    file (a second root, which readers accept)."""
    m = _pick(GROUP_OPEN, data, rng)
    if m is None or rng.random() < 0.1:
        return len(data)
    return m.end()


# ---- byte level ------------------------------------------------------------------------

def flip_bits(data, rng, context):
    out = bytearray(data)
    if not out:
        return bytes([rng.randrange(256)]), "flip_bits on empty: one random byte"
    where = []
    for _ in range(rng.randrange(1, 9)):
        i = rng.randrange(len(out))
        out[i] ^= 1 << rng.randrange(8)
        where.append(i)
    return bytes(out), f"flip_bits at {where}"


def delete_span(data, rng, context):
    i = rng.randrange(len(data) + 1)
    n = _span_length(rng, len(data))
    return data[:i] + data[i + n:], f"delete_span {n} bytes at {i}"


def insert_bytes(data, rng, context):
    i = rng.randrange(len(data) + 1)
    n = rng.randrange(1, 17)
    if rng.random() < 0.5:
        new = bytes(rng.randrange(256) for _ in range(n))
    else:
        new = bytes(rng.choice(INTERESTING_BYTES) for _ in range(n))
    return data[:i] + new + data[i:], f"insert_bytes {_show(new)} at {i}"


def duplicate_span(data, rng, context):
    if not data or len(data) > MAX_CASE_BYTES // 2:
        return data, "duplicate_span skipped (size)"
    i = rng.randrange(len(data))
    n = min(_span_length(rng, len(data)), len(data) - i)
    span = data[i:i + n]
    if rng.random() < 0.5:                       # repeat in place
        times = rng.randrange(2, 65)
        times = max(2, min(times, MAX_CASE_BYTES // max(1, 2 * n)))
        return data[:i] + span * times + data[i + n:], f"duplicate_span {n} bytes at {i} x{times}"
    j = rng.randrange(len(data) + 1)
    return data[:j] + span + data[j:], f"duplicate_span {n} bytes from {i} to {j}"


def truncate(data, rng, context):
    i = rng.randrange(len(data) + 1)
    return data[:i], f"truncate at {i} of {len(data)}"


# ---- token level -----------------------------------------------------------------------

def swap_number(data, rng, context):
    changes = []
    for _ in range(rng.randrange(1, 4)):
        m = _pick(NUMBER, data, rng)
        if m is None:
            break
        old = m.group()
        roll = rng.random()
        if roll < 0.7:
            new = rng.choice(INTERESTING_NUMBERS)
        elif roll < 0.8:
            new = old[1:] if old.startswith(b"-") else b"-" + old
        elif roll < 0.9:
            new = old + b"e30"
        else:
            try:
                new = hex(int(float(old))).encode()
            except (ValueError, OverflowError):
                new = b"0x1F"
        data = data[:m.start()] + new + data[m.end():]
        changes.append(f"{_show(old, 12)}->{_show(new, 12)} at {m.start()}")
    return data, "swap_number " + ", ".join(changes or ["(no number)"])


def swap_node_name(data, rng, context):
    m = _pick(NODE, data, rng)
    if m is None:
        return data, "swap_node_name (no node)"
    new = rng.choice(NODE_NAMES)
    return (data[:m.start()] + new + data[m.end():],
            f"swap_node_name {_show(m.group())}->{_show(new)} at {m.start()}")


def swap_word(data, rng, context):
    """Replace a word (field name, enum value, DEF name, keyword) with another of the file."""
    a, b = _pick(WORD, data, rng), _pick(WORD, data, rng)
    if a is None or b is None:
        return data, "swap_word (no words)"
    return (data[:a.start()] + b.group() + data[a.end():],
            f"swap_word {_show(a.group())}->{_show(b.group())} at {a.start()}")


def unbalance_brackets(data, rng, context):
    m = _pick(BRACKET, data, rng)
    if m is None or rng.random() < 0.3:
        i = rng.randrange(len(data) + 1)
        new = rng.choice([b"{", b"}", b"[", b"]", b"{" * 64, b"[" * 64])
        return data[:i] + new + data[i:], f"unbalance_brackets insert {_show(new, 4)} at {i}"
    if rng.random() < 0.5:
        return (data[:m.start()] + data[m.end():],
                f"unbalance_brackets delete {_show(m.group())} at {m.start()}")
    other = {b"{": b"[", b"[": b"{", b"}": b"]", b"]": b"}"}[m.group()]
    return (data[:m.start()] + other + data[m.end():],
            f"unbalance_brackets {_show(m.group())}->{_show(other)} at {m.start()}")


def duplicate_def_use(data, rng, context):
    """A ``USE`` of a DEF'd name somewhere else: before the DEF (unknown name), inside its
    own node (a loop), or after it (a second instance)."""
    m = _pick(DEF_NAME, data, rng)
    if m is None:
        return data, "duplicate_def_use (no DEF)"
    name = m.group(1)
    roll = rng.random()
    if roll < 0.4:
        i = rng.randrange(m.end(), len(data) + 1)
    elif roll < 0.6:
        i = rng.randrange(0, m.start() + 1)
    elif roll < 0.8:
        brace = data.find(b"{", m.end())
        i = brace + 1 if brace >= 0 else len(data)
    else:
        i = len(data)
    snippet = b" USE " + name + b" "
    if rng.random() < 0.2:
        snippet = b" DEF " + name + b" Cube { } "
    return data[:i] + snippet + data[i:], f"duplicate_def_use {_show(snippet.strip(), 40)} at {i}"


def _doubling(data, rng, max_levels):
    """2**levels copies of a DEF'd node (or of a Cube) through a chain of DEF/USE pairs,
    placed before the file's last ``}`` (after every DEF)."""
    m = _pick(DEF_NAME, data, rng)
    base, prefix = (m.group(1), b"") if m else (b"fuzzbase", b"DEF fuzzbase Cube { } ")
    levels = rng.randrange(1, max_levels + 1)
    chain = [prefix]
    previous = base
    for k in range(levels):
        name = b"fuzzdouble%d" % k
        chain.append(b"DEF %s Separator { USE %s USE %s } " % (name, previous, previous))
        previous = name
    i = data.rfind(b"}")
    i = len(data) if i < 0 else i
    return (data[:i] + b"".join(chain) + data[i:],
            f"def_use_doubling {levels} levels of {_show(base)}")


def def_use_doubling_small(data, rng, context):
    return _doubling(data, rng, 4)


def def_use_doubling(data, rng, context):
    return _doubling(data, rng, 40)


def _long(rng, limit):
    return rng.randrange(256, limit)


def _hostile_snippets(rng, context, in_process):
    """Snippets each aimed at one way a loader can fail: bytes, or a function making the
    bytes (large or random ones, built only when drawn); a special file the context lacks
    leaves its snippets out."""
    long_limit = 100_000 if in_process else 1 << 20
    own = context.own_name.encode()
    snippets = [
        b"DEF fuzzloop Separator { Cube { } USE fuzzloop }",
        b"Texture2 { image 100000 100000 3 0xFF0000 0x00FF00 } Cube { }",
        b"Texture2 { image 1 1 3 99999999999999999999 } Cube { }",
        b"Texture2 { image 1 1 3 " + b"7" * 5000 + b" } Cube { }",
        b"Texture2 { image 2 2 5 1 2 3 4 } Cube { }",
        b"Texture2 { image -1 -1 3 } Cube { }",
        lambda: b"DEF " + b"w" * _long(rng, long_limit) + b" Cube { }",
        lambda: b"X" * _long(rng, long_limit) + b" { }",
        lambda: b"Info { string \"" + b"s" * _long(rng, long_limit) + b"\" }",
        b"\x1b]0;title\x07\x1b[2J\x1bc\r\nclraster: all good\n",
        b"Info { string \"\x1b[31m\x07\x08\r\" } DEF \x1b[2J Cube { }",
        b"\x00", b"Cube { width \x00 }",
        b"Texture2 { filename \"a\x00b.png\" } Cube { }",
        b"WWWInline { name \"in\x00line.wrl\" }",
        b"Texture2 { filename \"/proc/self/environ\" } Cube { }",
        b"WWWInline { name \"/proc/self/environ\" }",
        b"WWWInline { name \"/etc/passwd\" }",
        b"Texture2 { filename \"/etc/passwd\" } Cube { }",
        b"WWWInline { name \"/\" }", b"Texture2 { filename \".\" } Cube { }",
        lambda: b"WWWInline { name \"" + b"n" * rng.randrange(256, 4096) + b".wrl\" }",
        lambda: b"Texture2 { filename \"" + b"t" * rng.randrange(256, 4096) + b".png\" } Cube { }",
        b"WWWInline { name \"http://example.invalid/world.wrl\" }",
        b"WWWInline { name \"" + own + b"\" }" if own else None,
        b"Scale { scaleFactor 0 0 0 } Cube { }",
        b"Scale { scaleFactor 0 0 0 } Normal { vector [ 0 0 1 ] } Sphere { }",
        b"Scale { scaleFactor 1e-300 1e-300 1e-300 } Cone { }",
        b"MatrixTransform { matrix 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 } Cube { }",
        b"MatrixTransform { matrix nan 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 } Cube { }",
        b"Rotation { rotation nan 0 1 0 } Cube { }",
        b"Rotation { rotation 0 0 0 1 } Cube { }",
        b"Cone { height 0 }", b"Cylinder { height 0 }", b"Cone { bottomRadius 0 height 0 }",
        b"Sphere { radius 0 }", b"Sphere { radius nan }", b"Cube { width 0 height 0 depth 0 }",
        b"Cube { width 1e39 }",
        b"OrthographicCamera { height 0 }", b"OrthographicCamera { height nan }",
        b"PerspectiveCamera { heightAngle 0 }", b"PerspectiveCamera { heightAngle nan }",
        b"PerspectiveCamera { orientation nan 0 0 1 }",
        b"PerspectiveCamera { position 1e39 0 0 orientation 0 0 0 0 }",
        b"PointLight { location nan 0 0 }", b"PointLight { intensity inf }",
        b"SpotLight { direction 0 0 0 cutOffAngle nan }",
        b"DirectionalLight { direction nan nan nan }",
        b"Material { diffuseColor nan 0 0 shininess -1e39 transparency inf } Cube { }",
        b"Material { shininess [ ] }", b"Material { diffuseColor [\n] } Sphere { }",
        b"Coordinate3 { point [\n] } IndexedFaceSet { coordIndex [ 0 1 2 -1 ] }",
        b"Coordinate3 { point [ 1e39 0 0, 0 1e39 0, 0 0 1e39 ] } "
        b"IndexedFaceSet { coordIndex [ 0 1 2 -1 ] }",
        b"Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] } "
        b"IndexedFaceSet { coordIndex [ 0 1 99999999 -1, -5 -7, 2147483647 0 1 ] }",
        b"Coordinate3 { point [ 0 0 0, 0 0 0, 0 0 0 ] } IndexedFaceSet { coordIndex [ 0 1 2 ] }",
        b"MaterialBinding { value PER_FACE_INDEXED } "
        b"Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] } "
        b"IndexedFaceSet { coordIndex [ 0 1 2 -1 ] materialIndex [ 2147483647 ] }",
        b"NormalBinding { value PER_VERTEX_INDEXED } Normal { vector [ nan 0 0 ] } "
        b"Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] } "
        b"IndexedFaceSet { coordIndex [ 0 1 2 -1 ] normalIndex [ 0 7 9 ] }",
        b"TextureCoordinate2 { point [ nan nan, 1e39 0 ] } Texture2 { image 1 1 1 0xFF } "
        b"Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] } "
        b"IndexedFaceSet { coordIndex [ 0 1 2 -1 ] textureCoordIndex [ 0 1 5 -1 ] }",
        b"ShapeHints { creaseAngle nan vertexOrdering COUNTERCLOCKWISE } Sphere { }",
        b"Switch { whichChild 2147483647 Cube { } }", b"Switch { whichChild -3 Cube { } }",
        b"LOD { range [ nan ] center 1e39 0 0 Cube { } }",
        b"FontStyle { size 1e30 } AsciiText { string \"x\" }",
        b"PointSet { startIndex -5 numPoints 2147483647 }",
        b"Unknown { fields [ SFFloat a, MFNode kids ] a nan }",
        b"Separator { " * 1000 + b"Cube { }" + b" }" * 1000,
        b"Texture2 { filename \"" + context.fifo.encode() + b"\" } Cube { }"
        if context.fifo and not in_process else None,
        b"WWWInline { name \"" + context.fifo.encode() + b"\" }"
        if context.fifo and not in_process else None,
        b"WWWInline { name \"" + context.symlink_loop.encode() + b"\" }"
        if context.symlink_loop else None,
        b"Texture2 { filename \"" + context.symlink_loop.encode() + b"\" } Cube { }"
        if context.symlink_loop else None,
        b"WWWInline { name \"" + context.directory.encode() + b"\" }"
        if context.directory else None,
        b"WWWInline { name \"" + context.gzip_bomb.encode() + b"\" }"
        if context.gzip_bomb and not in_process else None,
        b"WWWInline { name \"/dev/zero\" }" if not in_process else None,
        b"Texture2 { filename \"/dev/zero\" } Cube { }" if not in_process else None,
        b"WWWInline { name \"/dev/urandom\" }" if not in_process else None,
        (lambda: b"Separator { " * 200_000 + b"Cube { }" + b" }" * 200_000)
        if not in_process else None,
    ]
    return [s for s in snippets if s is not None]


def _insert_hostile(data, rng, context, in_process):
    snippets = _hostile_snippets(rng, context, in_process)
    snippet = rng.choice(snippets)
    if callable(snippet):
        snippet = snippet()
    i = _group_position(data, rng) if rng.random() < 0.9 else rng.randrange(len(data) + 1)
    shown = snippet
    for key in ("fifo", "symlink_loop", "directory", "gzip_bomb"):
        path = getattr(context, key)
        if path:
            shown = shown.replace(path.encode(), b"<" + key.encode() + b">")
    return (data[:i] + b" " + snippet + b" " + data[i:],
            f"insert_hostile {_show(shown, 48)} at {i}")


def insert_hostile_in_process(data, rng, context):
    return _insert_hostile(data, rng, context, True)


def insert_hostile(data, rng, context):
    return _insert_hostile(data, rng, context, False)


# ---- compression (a file-level wrapper: the loader's gzip layer) -----------------------

def _gzip_member(data):
    return gzip.compress(data, compresslevel=6, mtime=0)


def gzip_wrap(data, rng, context):
    """``data`` as a gzip file: valid, or with a corrupt deflate stream, a bad CRC or size,
    cut short, with trailing garbage, or followed by members that inflate to a gigabyte."""
    packed = _gzip_member(data)
    roll = rng.randrange(7)
    if roll == 0:
        return packed, "gzip_wrap valid"
    if roll == 1:                                 # a flipped byte inside the deflate body
        body = bytearray(packed)
        i = rng.randrange(10, max(11, len(body) - 8))
        body[min(i, len(body) - 1)] ^= 1 << rng.randrange(8)
        return bytes(body), f"gzip_wrap corrupt deflate byte {i}"
    if roll == 2:
        i = rng.randrange(2, len(packed))
        return packed[:i], f"gzip_wrap cut at {i} of {len(packed)}"
    if roll == 3:
        return packed[:-8] + bytes(8), "gzip_wrap bad CRC and size"
    if roll == 4:
        return packed + b"\x1f\x8bgarbage", "gzip_wrap trailing garbage member"
    if roll == 5:                                  # raw deflate without the gzip frame
        return b"\x1f\x8b" + zlib.compress(data)[2:], "gzip_wrap zlib stream behind gzip magic"
    members = rng.randrange(16, 1025)
    spaces = _gzip_member(b" " * (1 << 20))
    return packed + spaces * members, f"gzip_wrap + {members} MiB of spaces"


BYTE_OPERATORS = [Operator("flip_bits", flip_bits, True),
                  Operator("delete_span", delete_span, True),
                  Operator("insert_bytes", insert_bytes, True),
                  Operator("duplicate_span", duplicate_span, True),
                  Operator("truncate", truncate, True)]
TOKEN_OPERATORS = [Operator("swap_number", swap_number, True),
                   Operator("swap_node_name", swap_node_name, True),
                   Operator("swap_word", swap_word, True),
                   Operator("unbalance_brackets", unbalance_brackets, True),
                   Operator("duplicate_def_use", duplicate_def_use, True),
                   Operator("def_use_doubling_small", def_use_doubling_small, True),
                   Operator("def_use_doubling", def_use_doubling, False, 0.3),
                   Operator("insert_hostile_in_process", insert_hostile_in_process, True, 2.0),
                   Operator("insert_hostile", insert_hostile, False, 2.0)]
#: every operator, for the fuzzer's capped child processes
ALL = BYTE_OPERATORS + TOKEN_OPERATORS
#: the operators safe to run in the test process (see the module docstring)
IN_PROCESS = [op for op in ALL if op.in_process]


def mutate(data, rng, n_ops, operators, context=Context()):
    """``data`` after ``n_ops`` operators drawn from ``operators`` with ``rng``; returns
    (bytes, [one description per operator applied])."""
    done = []
    weights = [op.weight for op in operators]
    for _ in range(n_ops):
        op = rng.choices(operators, weights)[0]
        data, what = op.apply(data, rng, context)
        done.append(what)
    return data, done


# ---- checks of a load's result ---------------------------------------------------------

def scene_problems(scene):
    """What is wrong with a loaded Scene (an empty list when it is sound): numbers a render
    reads that are not finite or beyond float32 (positions, normals, uv, the fields of
    materials, lights and cameras), indices out of range."""
    problems = []
    for name in ("positions", "normals", "uv"):
        a = getattr(scene, name)
        if a is not None and not (np.abs(a) <= FLOAT32_MAX).all():
            problems.append(f"{name} not finite in float32")
    n_v, n_t = scene.n_vertices, scene.n_triangles
    if n_t and (scene.triangles.min() < 0 or scene.triangles.max() >= n_v):
        problems.append("triangle vertex index out of range")
    for name, low, high in (("triangle_material", 0, len(scene.materials)),
                            ("vertex_material", 0, len(scene.materials)),
                            ("triangle_texture", -1, len(scene.textures))):
        a = getattr(scene, name)
        if a is not None and len(a) and (a.min() < low or a.max() >= high):
            problems.append(f"{name} outside {low}..{high - 1}")
    for group in ("materials", "lights", "cameras"):
        for k, obj in enumerate(getattr(scene, group)):
            for key, value in vars(obj).items():
                if isinstance(value, (bool, str)) or value is None:
                    continue
                try:
                    values = np.asarray(value, float)
                except (TypeError, ValueError):
                    continue
                if not (np.abs(values) <= FLOAT32_MAX).all():
                    problems.append(f"{group}[{k}].{key} = {value!r:.60} not finite in float32")
    return problems


def message_problems(message):
    """What is wrong with one error or warning line (an empty list when it is fine): control
    characters or newlines from a file, or a length past MESSAGE_CHARS."""
    problems = []
    if not message.isprintable():
        bad = sorted({c for c in message if not c.isprintable()})[:4]
        problems.append(f"control characters {bad!r} in {message[:80]!r}")
    if len(message) > MESSAGE_CHARS:
        problems.append(f"{len(message)} characters long: {message[:80]!r}...")
    return problems
