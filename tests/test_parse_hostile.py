"""The VRML 1.0 parser on hostile and unusual input: every input parses or raises a
ParseError naming file, line and column, with tokens quoted short and escaped; no other
exception, no allocation a file's text does not pay for, no content of a non-VRML file in a
message."""
import random
import textwrap

import numpy as np
import pytest

from clraster.errors import QUOTE_CHARS, ClrasterError, ParseError, quote
from clraster.scene import vrml_parse
from clraster.scene.vrml_parse import Node, parse_text
from clraster.scene.warnings_log import WarningLog
from conftest import SCENES, SHARED_VRML, run_limited

HEADER = "#VRML V1.0 ascii\n"


def parse(body, name="x.wrl"):
    return parse_text(HEADER + body, name, WarningLog())


def parse_error(body, name="x.wrl"):
    with pytest.raises(ParseError) as info:
        parse(body, name)
    assert info.value.line >= 1 and info.value.column >= 1
    assert str(info.value).startswith(f"{name}:{info.value.line}:{info.value.column}: ")
    return info.value


# -- positions on demand -----------------------------------------------------------------
def test_node_lines_are_computed_on_demand_and_right():
    lines = [f"Translation {{ translation {i} 0 0 }}" for i in range(50)]
    lines.insert(20, "")
    root = parse("\n".join(lines) + "\nDEF d\n  Cube { }\n", "p.wrl")
    kids = root.children
    assert [k.line for k in kids[:3]] == [2, 3, 4]
    assert kids[20].line == 23                        # after the empty line
    assert kids[-1].type == "Cube" and kids[-1].line == 53   # a DEF'd node: its DEF's line
    assert all(k.filename == "p.wrl" for k in kids)
    assert root.line == 1
    made = Node("Cube", fields={"width": 2.0}, children=[], line=7, filename="m.wrl")
    assert (made.line, made.filename, made.kind, made.fields) == (7, "m.wrl", "Cube",
                                                                  {"width": 2.0})


def test_line_index_counts_only_newlines():
    text = "a\nbb\n\ncé\n" * 3
    src = vrml_parse.Source(text, "s.wrl")
    assert src.line_col(0) == (1, 1)
    assert src.line_col(text.index("bb")) == (2, 1)
    assert src.line_col(text.index("é")) == (4, 2)
    assert src.line_col(len(text)) == (13, 1)


# -- valid but unusual syntax: empty lists -----------------------------------------------
@pytest.mark.parametrize("inside", ["", " ", "\n", "\n\n  \t", " , ", "# none\n", "\n# a ] b\n"])
def test_empty_lists_are_empty_for_every_numeric_type(inside):
    root = parse(f"""
        Coordinate3 {{ point [{inside}] }}
        Material {{ diffuseColor [{inside}] shininess [{inside}] transparency [{inside}] }}
        IndexedFaceSet {{ coordIndex [{inside}] materialIndex [{inside}] }}
        TextureCoordinate2 {{ point [{inside}] }}
        LOD {{ range [{inside}] }}
        Info {{ string "x" }}
        AsciiText {{ string [{inside}] width [{inside}] }}
        """)
    coords, mat, ifs, tex, lod, _, text = root.children
    expect = [(coords.fields["point"], (0, 3)), (mat.fields["diffuseColor"], (0, 3)),
              (mat.fields["shininess"], (0,)), (mat.fields["transparency"], (0,)),
              (ifs.fields["coordIndex"], (0,)), (ifs.fields["materialIndex"], (0,)),
              (tex.fields["point"], (0, 2)), (lod.fields["range"], (0,)),
              (text.fields["width"], (0,))]
    for arr, shape in expect:
        assert isinstance(arr, np.ndarray) and arr.shape == shape
    assert ifs.fields["coordIndex"].dtype == np.int64
    assert text.fields["string"] == []


def test_single_values_and_lists_keep_their_values_and_the_last_one_wins():
    root = parse("""
        Material { shininess 0.25 diffuseColor 1 0.5 0 transparency [ 0.5, ] }
        Coordinate3 { point [ 0 0 0 ] point 1 2 3 }
        Coordinate3 { point 1 2 3 point [ 4 5 6, 7 8 9 ] }
        Transform { translation 1 2 3 rotation 0 1 0 1.5 translation 4 5 6 }
        """)
    mat, c1, c2, tr = root.children
    assert mat.fields["shininess"].tolist() == [0.25]
    assert mat.fields["diffuseColor"].tolist() == [[1.0, 0.5, 0.0]]
    assert mat.fields["transparency"].tolist() == [0.5]
    assert c1.fields["point"].tolist() == [[1.0, 2.0, 3.0]]
    assert c2.fields["point"].tolist() == [[4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]
    assert tr.fields["translation"].tolist() == [4.0, 5.0, 6.0]
    assert tr.fields["rotation"].tolist() == [0.0, 1.0, 0.0, 1.5]


def test_numbers_equal_pythons_in_small_and_large_lists():
    rng = np.random.default_rng(3)
    vals = np.concatenate([rng.normal(0, 10, 3000), rng.normal(0, 1e30, 300),
                           [0.0, -0.0, 1e-300, 5e-324, 1.7976931348623157e308]])
    vals = vals[: len(vals) // 3 * 3]
    words = [repr(float(v)) for v in vals] + ["+.5", "-3.", "7", "0x1F", "017", "1E+2"]
    expect = [float(w) for w in words[:-3]] + [31.0, 17.0, 100.0]   # floats are decimal
    small = parse("Coordinate3 { point [ %s ] }" % ", ".join(words[:30]))
    assert small.children[0].fields["point"].ravel().tolist() == expect[:30]
    lines = "\n".join(" ".join(words[i:i + 3]) + "," for i in range(0, len(words), 3))
    repeat = vrml_parse.NUMBER_BLOCK_CHARS // len(lines) + 2
    body = "Coordinate3 { point [\n" + "\n".join([lines] * repeat) + "\n] }"
    assert len(body) > vrml_parse.NUMBER_BLOCK_CHARS     # read in several blocks
    got = parse(body).children[0].fields["point"]
    assert got.shape == (len(words) // 3 * repeat, 3)
    assert got.ravel().tolist() == expect * repeat


def test_integer_lists_take_every_sflong_notation():
    root = parse("IndexedFaceSet { coordIndex [ 0x10, 010, +2, -1, 1.0, 3e0 ] }")
    assert root.children[0].fields["coordIndex"].tolist() == [16, 8, 2, -1, 1, 3]


# -- bad numbers are errors naming the token ---------------------------------------------
@pytest.mark.parametrize("bad", ["x", "1..2", "--1", "1e", "1-2", "1.2.3", "1_0", "0x", "é",
                                 "1\x00", "[", "}"])
@pytest.mark.parametrize("where", ["middle", "last"])
def test_bad_number_in_a_list_names_the_token(bad, where):
    items = ["1 2 3", bad, "4 5"] if where == "middle" else ["1 2 3 4 5", bad]
    err = parse_error("Coordinate3 {\n point [ " + " ".join(items) + " ] }")
    assert "Coordinate3.point" in str(err) and err.line == 3
    assert quote(bad) in str(err)


@pytest.mark.parametrize("bad", ["1.5", "99999999999", "-2147483648", "2147483648", "1e30",
                                 "nan", "0x80000000"])
def test_bad_index_is_an_error(bad):
    err = parse_error(f"IndexedFaceSet {{ coordIndex [ 0 1 2 {bad} ] }}")
    assert "coordIndex" in str(err) and "expected an integer" in str(err)


def test_non_finite_floats_are_numbers():
    root = parse("Coordinate3 { point [ nan inf -inf, 1 2 INF ] }")
    p = root.children[0].fields["point"]
    assert np.isnan(p[0, 0]) and p[0, 1] == np.inf and p[0, 2] == -np.inf and p[1, 2] == np.inf


def test_first_bad_list_in_the_file_is_the_one_reported():
    body = "".join(f"Coordinate3 {{ point [ {i} 0 0 ] }}\n" for i in range(200))
    body += "Coordinate3 { point [ 0 0 bad1 ] }\n" + "IndexedFaceSet { coordIndex [ bad2 ] }\n"
    err = parse_error(body + "Separator {\n")          # a later syntax error too
    assert "'bad1'" in str(err) and err.line == 202
    err = parse_error(body.replace("bad1", "0"))
    assert "'bad2'" in str(err) and err.line == 203
    err = parse_error("Coordinate3 { point [ 0 0 0 1 ] }")
    assert "4 numbers is not a multiple of 3" in str(err)


def test_a_large_list_with_a_bad_token_names_it():
    lines = "\n".join("%d.5 0 1," % i for i in range(200_000))
    assert len(lines) > 2 * vrml_parse.NUMBER_BLOCK_CHARS
    err = parse_error("Coordinate3 { point [\n" + lines + "\n 1 oops 2\n] }")
    assert "'oops'" in str(err) and err.line == 200_003


# -- SFImage -----------------------------------------------------------------------------
@pytest.mark.parametrize("image, message", [
    ("1 1 3 99999999999999999999", "expected pixel 1 of 1"),
    ("1 1 3 " + "9" * 5000, "expected pixel 1 of 1"),
    ("1 1 3 4294967296", "beyond 32 bits"),
    ("1 1 3 -2147483649", "beyond 32 bits"),
    ("2 2 3 0xFF 0xFF 0xFF", "expected pixel 4 of 4"),
    ("1 1 3 0xFFg", "expected pixel 1 of 1"),
    ("-1 1 3", "bad image size"),
    ("1 1 5 0", "bad image size"),
    ("2147483648 1 3", "expected an integer"),
])
def test_bad_sfimage_is_a_parse_error(image, message):
    err = parse_error(f"Texture2 {{\n image {image} }}")
    assert message in str(err) and err.line == 3
    assert len(str(err)) < 200


def test_huge_declared_image_is_refused_before_allocating():
    code = textwrap.dedent("""
        from clraster.scene.vrml_parse import parse_text
        from clraster.scene.warnings_log import WarningLog
        from clraster.errors import ParseError
        for size in ("100000 100000 3", "2147483647 2147483647 4", "65536 65536 4"):
            try:
                parse_text("#VRML V1.0 ascii\\nTexture2 { image %s 0xFF 0xFF }" % size,
                           "x.wrl", WarningLog())
            except ParseError as exc:
                print(exc)
        """)
    proc = run_limited(["-c", code], timeout=30, memory_bytes=1 << 30)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout.strip().splitlines()
    assert len(out) == 3 and all("more than the rest of the file can hold" in s for s in out)


def test_sfimage_pixels_in_every_notation():
    root = parse("Texture2 { image 3 2 4 0xFF0000FF, 255 -1\n 017 0 4294967295 }")
    w, h, nc, vals = root.children[0].fields["image"]
    assert (w, h, nc) == (3, 2, 4)
    assert vals.dtype == np.int64 and vals.tolist() == [0xFF0000FF, 255, -1, 15, 0, 2**32 - 1]
    root = parse("Texture2 { image 0 0 0 wrapS CLAMP }")
    assert root.children[0].fields["image"][3].size == 0
    assert root.children[0].fields["wrapS"] == "CLAMP"


def test_large_inline_image_parses():
    n = 512 * 256
    pixels = " ".join("0x%06X" % (i * 2654435761 % (1 << 24)) for i in range(n))
    root = parse(f"Texture2 {{ image 512 256 3 {pixels} }}")
    vals = root.children[0].fields["image"][3]
    assert vals.size == n and vals[1] == 2654435761 % (1 << 24)


# -- messages ----------------------------------------------------------------------------
def test_messages_quote_tokens_short_and_escaped():
    word = "\x1b[2J" + "w" * 10_000_000
    for body in (f"Material {{ diffuseColor 1 {word} 0 }}", f"{word} {{ }}",
                 f"Coordinate3 {{ point [ 0 0 {word} ] }}", f"Separator {{ USE {word} }}",
                 f"Texture2 {{ image 1 1 1 {word} }}", f"DEF {word} USE"):
        err = parse_error(body)
        msg = str(err)
        assert len(msg) < 3 * QUOTE_CHARS + 150, msg[:300]
        assert "\x1b" not in msg and "\\x1b" in msg


def test_warnings_quote_names():
    log = WarningLog()
    parse_text(HEADER + "Fog\x07x { }\nMaterial { odd\x1bfield 3 }", "w.wrl", log)
    msgs = log.messages()
    assert len(msgs) == 2 and all("\x07" not in m and "\x1b" not in m for m in msgs)
    assert msgs[0].startswith("w.wrl:2:1: unknown node")


@pytest.mark.parametrize("content", ["root:x:0:0:root:/root:/bin/bash\n", "SECRET=hunter2\x00",
                                     "", "   \n#VRML V1.0 ascii\n", "\x1b]0;pwned\x07"])
def test_header_check_never_quotes_a_non_vrml_file(content):
    with pytest.raises(ParseError) as info:
        parse_text(content, "/etc/passwd", WarningLog())
    msg = str(info.value)
    assert "lacks the '#VRML V1.0 ascii' header" in msg
    for piece in ("root", "SECRET", "hunter2", "pwned", "bash"):
        assert piece not in msg


def test_header_names_the_version_of_other_vrml_files():
    for text, version in [("#VRML V2.0 utf8\n", "V2.0"), ("#VRML V3.0\n", "V3.0")]:
        with pytest.raises(ParseError, match=f"found version {version}"):
            parse_text(text, "x.wrl", WarningLog())
    with pytest.raises(ParseError) as info:
        parse_text("#VRML V2" + "9" * 500 + "\x1b\n", "x.wrl", WarningLog())
    assert len(str(info.value)) < 150 and "\x1b" not in str(info.value)


def test_bom_nul_cr_and_replacement_characters():
    root = parse_text("\ufeff" + HEADER + "Cube { }", "b.wrl", WarningLog())
    assert [c.type for c in root.children] == ["Cube"]
    root = parse("Separator {\r Cube { width 3 }\r}\r")          # lone CR is whitespace
    assert root.children[0].children[0].fields["width"] == 3.0
    log = WarningLog()
    root = parse_text(HEADER + "Cu\x00be { }\nCube { }\nSep\ufffd { }", "n.wrl", log)
    assert [c.type for c in root.children] == ["Cube"]
    assert any("\\x00" in m for m in log.messages())
    err = parse_error("Coordinate3 { point [ 1 2 \ufffd ] }")
    assert "'\ufffd'" in str(err)


# -- DEF/USE and self-described nodes ----------------------------------------------------
def test_def_use_edge_cases():
    err = parse_error("DEF a Separator { USE a }")              # not yet defined inside
    assert "unknown name 'a'" in str(err)
    root = parse("DEF a Cube { } DEF a Separator { USE a }")    # the earlier binding
    assert root.children[1].children[0] is root.children[0]
    root = parse("DEF f Fog { } Separator { USE f }")           # DEF of a skipped node
    assert root.children[0].children[0].type == "Fog"
    err = parse_error("Material { USE diffuseColor }")
    assert "unknown name 'diffuseColor'" in str(err)
    for body, message in [("DEF", "a name after DEF"), ("DEF x", "a node type after DEF"),
                          ("DEF x Cube", "expected '{' after 'Cube'"), ("USE", "a name after USE"),
                          ("DEF x USE y", "expected '{' after 'USE'")]:
        assert message in str(parse_error(body))


def test_self_described_nodes_with_odd_declarations():
    log = WarningLog()
    root = parse_text(HEADER + """
        Ext1 { fields [ SFFloat isA ] isA 3 }
        Ext2 { fields [ MFFloat isA ] isA [ 1 2 ] }
        Ext3 { fields [ SFString isA, SFFloat radius ] isA "Sphere" radius 2 }
        Cube { fields [ MFString width ] width 3 }
        """, "e.wrl", log)
    e1, e2, e3, cube = root.children
    assert e1.kind == "Ext1" and e2.kind == "Ext2" and e3.kind == "Sphere"
    assert cube.fields["width"] == 3.0            # a standard field keeps its standard type
    assert sum("no known isA" in m for m in log.messages()) == 2
    assert "expected '[' after fields" in str(parse_error("Ext { fields SFFloat a }"))
    assert "a field name" in str(parse_error("Ext { fields [ SFFloat ] }"))


# -- no other exception, whatever the input ----------------------------------------------
TOKENS = ["{", "}", "[", "]", ",", "-1", "DEF x", "USE x", '"', "#", "0x1F", "1e99", "nan", "(",
          "|", ")", "fields [ SFFloat a ]", "fields [", "image 2 2 3", "isA", "\x00", "\ufeff",
          "\\", "1..2", "--1", "1e", "point [", "coordIndex [", "Texture2 {", "9" * 30, "0x",
          "\r", "fields [ MFFloat isA ] isA [ 1 ]", "image 1 1 3 99999999999999999999"]


def mutate(rng, text):
    for _ in range(rng.randint(1, 6)):
        pos, op = rng.randint(0, len(text)), rng.random()
        if op < 0.3:
            text = text[:pos] + text[pos + rng.randint(1, 30):]
        elif op < 0.6:
            text = text[:pos] + " " + rng.choice(TOKENS) + " " + text[pos:]
        elif op < 0.8:
            a, b = sorted((pos, rng.randint(0, len(text))))
            n = rng.randint(1, 20)
            text = text[:a] + text[b:b + n] + text[a + n:b] + text[a:a + n] + text[b + n:]
        else:
            text = text[:pos] + "".join(chr(rng.randint(0, 300)) for _ in range(3)) + text[pos:]
    return text


def test_mutated_worlds_parse_or_raise_project_errors():
    seeds = [p.read_text(errors="replace") for p in sorted(SCENES.glob("*.wrl"))]
    if SHARED_VRML.is_dir():
        seeds += [p.read_text(errors="replace") for p in sorted(SHARED_VRML.rglob("*.wrl"))
                  if p.stat().st_size < 200_000]
    rng = random.Random(11)
    outcomes = {"ok": 0, "error": 0}
    for _ in range(400):
        text = mutate(rng, rng.choice(seeds))
        try:
            parse_text(text, "m.wrl", WarningLog())
            outcomes["ok"] += 1
        except ClrasterError as exc:
            assert isinstance(exc, ParseError) and exc.line >= 1 and exc.column >= 1
            assert len(str(exc)) < 500 and not any(ord(c) < 32 for c in str(exc))
            outcomes["error"] += 1
    assert outcomes["ok"] and outcomes["error"]
