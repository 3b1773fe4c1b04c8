"""Every file a world names gets a clean answer: the scene file, gzip streams, inlines and
texture names (FIFOs, devices, loops, bad names, URLs), confinement, and the routing of
Python warnings into the loader's warnings."""
import gzip
import json
import os
import struct
import sys
import threading
import warnings
import zlib

import numpy as np
import pytest

import clraster
from clraster.scene import files, vrml
from clraster.scene.files import FileRefused, resolve_reference
from clraster.scene.vrml import loads
from conftest import assert_one_line_error, run_limited

HEADER = "#VRML V1.0 ascii\n"
CUBE = HEADER + "Separator { Cube {} }\n"


def world_with(node):
    return HEADER + "Separator { " + node + " Cube {} }\n"


# -- compressed input --------------------------------------------------------------------
def gzip_member(data):
    return gzip.compress(data, mtime=0)


@pytest.mark.parametrize("case", ["corrupt", "truncated", "crc", "length", "garbage",
                                  "header only", "bad method"])
def test_broken_gzip_is_a_scene_error(tmp_path, case):
    good = gzip_member(CUBE.encode())
    data = {"corrupt": good[:10] + bytes([good[10] ^ 0xFF]) + b"\xff" * 8 + good[19:],
            "truncated": good[:-5],
            "crc": good[:-8] + struct.pack("<I", zlib.crc32(b"x")) + good[-4:],
            "length": good[:-4] + struct.pack("<I", 7),
            "garbage": good + b"not a gzip member",
            "header only": good[:10],
            "bad method": good[:2] + b"\x07" + good[3:]}[case]
    p = tmp_path / "w.wrl.gz"
    p.write_bytes(data)
    with pytest.raises(clraster.SceneError) as info:
        clraster.load(p)
    msg = str(info.value)
    assert str(p) in msg and "gzip" in msg and "\n" not in msg
    assert not isinstance(info.value, clraster.BudgetError)


def test_every_corrupted_byte_of_a_gzip_world_ends_cleanly(tmp_path):
    good = gzip_member(CUBE.encode())
    p = tmp_path / "w.wrl.gz"
    outcomes = set()
    for i in range(len(good)):
        for flip in (0x01, 0x80, 0xFF):
            p.write_bytes(good[:i] + bytes([good[i] ^ flip]) + good[i + 1:])
            try:
                clraster.load(p)
                outcomes.add("loaded")
            except clraster.ClrasterError:
                outcomes.add("error")
    assert outcomes == {"loaded", "error"}     # e.g. the mtime and OS bytes do not matter


def test_concatenated_members_and_zero_padding_are_read(tmp_path):
    text = CUBE.encode()
    p = tmp_path / "w.wrl.gz"
    p.write_bytes(gzip_member(text[:20]) + gzip_member(b"") + gzip_member(text[20:])
                  + b"\x00" * 64)
    assert clraster.load(p).n_triangles == 12


def test_gzip_output_is_capped_by_the_file_budget(tmp_path):
    p = tmp_path / "w.wrl.gz"
    p.write_bytes(gzip_member(CUBE.encode() + b" " * 5000))
    limits = clraster.LoadLimits(max_file_bytes=len(CUBE) + 5000)
    assert clraster.load(p, limits=limits).n_triangles == 12
    with pytest.raises(clraster.BudgetError, match="max_file_bytes"):
        clraster.load(p, limits=clraster.LoadLimits(max_file_bytes=len(CUBE) + 4999))
    # the plain text is held to the same budget
    p.write_bytes(CUBE.encode() + b" " * 5000)
    with pytest.raises(clraster.BudgetError, match="max_file_bytes"):
        clraster.load(p, limits=clraster.LoadLimits(max_file_bytes=len(CUBE) + 4999))


def spaces_gzip(path, mib_count=1024):
    """A gzip file of a VRML header and ``mib_count`` MiB of spaces, about 1 KB per MiB: deflate
    with a full flush after each MiB of spaces makes every MiB the same compressed block,
    so it is streamed out once and repeated (the CRC is computed over the real data)."""
    mib = b" " * (1 << 20)
    head = HEADER.encode()
    deflate = zlib.compressobj(9, zlib.DEFLATED, -zlib.MAX_WBITS)
    first = deflate.compress(head) + deflate.flush(zlib.Z_FULL_FLUSH)
    block = deflate.compress(mib) + deflate.flush(zlib.Z_FULL_FLUSH)
    assert block == deflate.compress(mib) + deflate.flush(zlib.Z_FULL_FLUSH)
    n = mib_count
    crc = zlib.crc32(head)
    for _ in range(n):
        crc = zlib.crc32(mib, crc)
    with open(path, "wb") as f:
        f.write(b"\x1f\x8b\x08\x00\x00\x00\x00\x00\x02\xff" + first)
        for _ in range(n):
            f.write(block)
        f.write(deflate.flush() + struct.pack("<II", crc, (len(head) + n * len(mib)) & 0xFFFFFFFF))


def test_spaces_gzip_construction_is_valid_gzip(tmp_path):
    p = tmp_path / "small.wrl.gz"
    spaces_gzip(p, mib_count=4)
    assert gzip.decompress(p.read_bytes()) == HEADER.encode() + b" " * (4 << 20)


def test_gzip_bomb_ends_quickly_with_a_budget_error(tmp_path):
    p = tmp_path / "bomb.wrl.gz"
    spaces_gzip(p)
    assert p.stat().st_size < 1_200_000
    code = ("import sys, resource, clraster\n"
            "try:\n    clraster.load(sys.argv[1])\n"
            "except clraster.BudgetError as e:\n    print('BUDGET', e)\n"
            "print(next(l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM:')))\n")
    proc = run_limited(["-c", code, p], timeout=10, memory_bytes=2 << 30)
    assert proc.returncode == 0, proc.stderr[-2000:]
    first, peak_kib = proc.stdout.strip().splitlines()
    assert first.startswith("BUDGET") and "max_file_bytes" in first and str(p) in first
    assert int(peak_kib) < 1_000_000, f"peak {int(peak_kib) >> 10} MiB"
    assert_one_line_error(run_limited(["-m", "clraster", "info", p], timeout=10))


# -- the scene file itself ---------------------------------------------------------------
def hostile_names(tmp_path):
    """name -> path of the scene-file cases that are not a readable regular file."""
    fifo = tmp_path / "fifo.wrl"
    os.mkfifo(fifo)
    loop = tmp_path / "loop.wrl"
    os.symlink(loop.name, loop)
    return {"missing": tmp_path / "missing.wrl", "directory": tmp_path, "fifo": fifo,
            "zero": "/dev/zero", "urandom": "/dev/urandom",
            "long name": tmp_path / ("x" * 300 + ".wrl"), "loop": loop}


def test_scene_file_that_cannot_be_read_is_one_line_error(tmp_path):
    cases = {k: str(v) for k, v in hostile_names(tmp_path).items()}
    cases["nul"] = str(tmp_path / "a\x00b.wrl")
    code = ("import json, sys, clraster\nout = {}\n"
            "for k, p in json.loads(sys.argv[1]).items():\n"
            "    try:\n        clraster.load(p); out[k] = 'loaded'\n"
            "    except clraster.SceneError as e:\n        out[k] = str(e)\n"
            "print(json.dumps(out))\n")
    proc = run_limited(["-c", code, json.dumps(cases)], timeout=10)
    assert proc.returncode == 0 and not proc.stderr, proc.stderr[-2000:]
    got = json.loads(proc.stdout)
    expect = {"missing": "not found", "directory": "a directory", "fifo": "FIFO",
              "zero": "character device", "urandom": "character device",
              "long name": "too long", "loop": "symbolic links", "nul": "NUL"}
    for k, words in expect.items():
        assert words in got[k] and "\n" not in got[k] and "scene file" in got[k], (k, got[k])
    for k in ("fifo", "zero", "directory"):
        assert_one_line_error(run_limited(["-m", "clraster", "info", cases[k]], timeout=10))


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads files whatever their mode")
def test_scene_file_without_permission_is_one_line_error(tmp_path):
    p = tmp_path / "w.wrl"
    p.write_text(CUBE)
    p.chmod(0)
    with pytest.raises(clraster.SceneError, match="permission denied"):
        clraster.load(p)


def test_scene_path_of_the_wrong_type_is_a_scene_error():
    with pytest.raises(clraster.SceneError, match="give a path"):
        clraster.load(None)


# -- names of textures and inlines -------------------------------------------------------
def test_hostile_texture_and_inline_names_are_warnings(tmp_path):
    """Each bad name is one warning; the cube is still drawn; nothing blocks or reads a
    device (run under a time limit and a memory cap)."""
    names = {k: str(v) for k, v in hostile_names(tmp_path).items()}
    names.update({"nul": "a\x00b", "url": "http://example.com/x", "host": "//server/x",
                  "drive": "C:\\textures\\x", "other host": "file://server/x"})
    code = ("import json, sys\nfrom clraster.scene.vrml import loads\nout = {}\n"
            "for k, n in json.loads(sys.argv[1]).items():\n"
            "    for node in ('Texture2 { filename \"%s\" }', 'WWWInline { name \"%s\" }'):\n"
            "        text = '#VRML V1.0 ascii\\nSeparator { ' + node % n + ' Cube {} }\\n'\n"
            "        s = loads(text, sys.argv[2])\n"
            "        out[k + ' ' + node.split()[0]] = [s.n_triangles, len(s.textures),\n"
            "                                          s.warnings]\n"
            "print(json.dumps(out))\n")
    names_json = json.dumps({k: v.replace("\\", "\\\\") for k, v in names.items()})
    proc = run_limited(["-c", code, names_json, tmp_path / "w.wrl"], timeout=10)
    assert proc.returncode == 0 and not proc.stderr, proc.stderr[-2000:]
    for case, (triangles, textures, warns) in json.loads(proc.stdout).items():
        assert triangles == 12 and textures == 0, case
        assert len(warns) == 1 and "w.wrl:" in warns[0], (case, warns)
        assert "\n" not in warns[0] and "\x00" not in warns[0]


def test_texture_and_inline_outside_a_byte_budget_are_warnings(tmp_path):
    (tmp_path / "big.wrl").write_text(CUBE + "#" * 1000)
    s = loads(world_with('WWWInline { name "big.wrl" }'), str(tmp_path / "w.wrl"),
              limits=clraster.LoadLimits(max_file_bytes=500))
    assert s.n_triangles == 12 and len(s.warnings) == 1 and "max_file_bytes" in s.warnings[0]


def test_inline_file_budget(tmp_path):
    for k in range(3):
        (tmp_path / f"i{k}.wrl").write_text(CUBE)
    text = world_with(" ".join(f'WWWInline {{ name "i{k}.wrl" }}' for k in range(3)))
    s = loads(text, str(tmp_path / "w.wrl"), limits=clraster.LoadLimits(max_inline_files=2))
    assert s.n_triangles == 36
    assert len(s.warnings) == 1 and "max_inline_files" in s.warnings[0]


@pytest.mark.parametrize("written, on_disk", [
    ("sub\\tex.wrl", "sub/tex.wrl"),            # a world made on Windows
    ("my%20world.wrl", "my world.wrl"),         # percent-escaped, not found as written
    ("100%25.wrl", "100%25.wrl"),               # a name as written wins
    ("file:sub/tex.wrl", "sub/tex.wrl"),
])
def test_name_forms(tmp_path, written, on_disk):
    (tmp_path / on_disk).parent.mkdir(exist_ok=True)
    (tmp_path / on_disk).write_text(CUBE)
    got = resolve_reference(str(tmp_path / "w.wrl"), written, clraster.LoadLimits())
    assert got == (tmp_path / on_disk).resolve()


def test_file_urls(tmp_path):
    (tmp_path / "a b.wrl").write_text(CUBE)
    limits = clraster.LoadLimits()
    for url in (f"file://{tmp_path}/a%20b.wrl", f"file://localhost{tmp_path}/a%20b.wrl"):
        assert resolve_reference("x.wrl", url, limits) == (tmp_path / "a b.wrl").resolve()
    for name in ("file://example.com/a.wrl", "https://example.com/a.wrl", "data:,x", "",
                 "//example.com/a.wrl", "D:/a.wrl", "x\x00y"):
        with pytest.raises(FileRefused):
            resolve_reference("x.wrl", name, limits)


# -- confinement and disclosure ----------------------------------------------------------
def test_confine_refuses_textures_and_inlines_outside(tmp_path):
    inside, outside = tmp_path / "upload", tmp_path / "private"
    inside.mkdir()
    outside.mkdir()
    (outside / "secret.wrl").write_text(CUBE)
    (outside / "tex.ppm").write_bytes(b"P6 1 1 255\n\x00\x00\x00")
    (inside / "ok.wrl").write_text(CUBE)
    os.symlink(outside / "secret.wrl", inside / "link.wrl")   # inside by name only
    world = inside / "w.wrl"
    world.write_text(world_with('WWWInline { name "ok.wrl" } WWWInline { name "link.wrl" } '
                                'WWWInline { name "../private/secret.wrl" } '
                                'Texture2 { filename "../private/tex.ppm" }'))
    free = clraster.load(world)
    assert free.n_triangles == 48 and len(free.textures) == 1 and not free.warnings
    s = clraster.load(world, confine=inside)
    assert s.n_triangles == 24 and len(s.textures) == 0
    assert len(s.warnings) == 3 and all("outside the confinement folder" in w
                                        for w in s.warnings)
    # the scene file itself is what the user named: read wherever it lies
    assert clraster.load(outside / "secret.wrl", confine=inside).n_triangles == 12


def test_confine_is_checked_on_the_opened_file(tmp_path):
    """A name that passed the check when resolved and is swapped for a link to a file
    outside before it is opened is still refused."""
    inside = tmp_path / "upload"
    inside.mkdir()
    (tmp_path / "secret.wrl").write_text(CUBE)
    (inside / "a.wrl").write_text(CUBE)
    limits = clraster.LoadLimits(confine=inside)
    path = resolve_reference(str(inside / "w.wrl"), "a.wrl", limits)
    (inside / "a.wrl").unlink()
    os.symlink(tmp_path / "secret.wrl", inside / "a.wrl")
    with pytest.raises(FileRefused, match="outside the confinement folder"):
        files.read_vrml_text(path, limits, "inline file", confined=True)


def test_texture_messages_never_quote_the_file(tmp_path):
    secret = b"SECRET-" + bytes(range(256)) + b"\x1b]0;forged\x07"
    names = []
    for k, head in enumerate((b"", b"P6", b"P3", b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff")):
        (tmp_path / f"t{k}.img").write_bytes(head + secret)
        names.append(f't{k}.img')
    text = world_with(" ".join(f'Separator {{ Texture2 {{ filename "{n}" }} Cube {{}} }}'
                               for n in names))
    s = loads(text, str(tmp_path / "w.wrl"))
    assert len(s.warnings) == len(names)
    for w in s.warnings:
        assert "SECRET" not in w and "forged" not in w and "\x1b" not in w, w


# -- resource errors and warnings --------------------------------------------------------
@pytest.mark.parametrize("error, kind", [(MemoryError, clraster.BudgetError),
                                         (RecursionError, clraster.SceneError)])
def test_resource_errors_become_project_errors(tmp_path, monkeypatch, error, kind):
    real_parse = vrml.parse_text
    (tmp_path / "deep.wrl").write_text(CUBE)
    world = tmp_path / "w.wrl"
    world.write_text(world_with('WWWInline { name "deep.wrl" }'))

    def parse(text, filename, log):
        if filename.endswith(("deep.wrl", "main.wrl")):
            raise error()
        return real_parse(text, filename, log)
    monkeypatch.setattr(vrml, "parse_text", parse)
    s = clraster.load(world)                    # an inline that fails so is a warning
    assert s.n_triangles == 12 and len(s.warnings) == 1 and "deep.wrl" in s.warnings[0]
    (tmp_path / "main.wrl").write_text(CUBE)
    with pytest.raises(kind, match="main.wrl"):
        clraster.load(tmp_path / "main.wrl")


OVERFLOWING = world_with("Coordinate3 { point [1e300 0 0, 0 1e300 0, 0 0 1] } "
                         "IndexedFaceSet { coordIndex [0, 1, 2, -1] }")
#: the loader itself keeps numpy quiet; this makes a numpy warning on purpose while loading,
#: as a library under it might (an overflow in float32)
NOISY_PARSE = ("import numpy as np, clraster.scene.vrml as v\nreal = v.parse_text\n"
               "def noisy(text, filename, log):\n"
               "    with np.errstate(over='warn'):\n        np.float32(3e38) * np.float32(10)\n"
               "    return real(text, filename, log)\nv.parse_text = noisy\n")


def test_numpy_warnings_become_scene_warnings_not_stderr(tmp_path):
    p = tmp_path / "w.wrl"
    p.write_text(OVERFLOWING)
    code = (NOISY_PARSE + "import sys, clraster\ns = clraster.load(sys.argv[1])\n"
            "print('\\n'.join(s.warnings))\n")
    proc = run_limited(["-c", code, p], timeout=10)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    assert any(line.startswith("w.wrl: RuntimeWarning: ") for line in lines), lines


def test_warning_routing_restores_python_state_and_is_per_thread(tmp_path, monkeypatch):
    real_parse = vrml.parse_text

    def parse(text, filename, log):             # a numpy warning while loading noisy.wrl
        if filename.endswith("noisy.wrl"):
            with np.errstate(over="warn"):
                np.float32(3e38) * np.float32(10)
        return real_parse(text, filename, log)
    monkeypatch.setattr(vrml, "parse_text", parse)
    before = (warnings.showwarning, list(warnings.filters))
    results, errors = {"noisy": [], "clean": []}, []

    def work(kind, text):
        try:
            for _ in range(15):
                results[kind].append(loads(text, str(tmp_path / f"{kind}.wrl")).warnings)
        except Exception as exc:                # reported below, on the test's thread
            errors.append(exc)
    threads = [threading.Thread(target=work, args=("noisy", OVERFLOWING)),
               threading.Thread(target=work, args=("clean", CUBE))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert all(any("RuntimeWarning" in w for w in ws) for ws in results["noisy"])
    assert all(ws == [] for ws in results["clean"])
    assert (warnings.showwarning, list(warnings.filters)) == before
    with warnings.catch_warnings(record=True) as seen:   # outside a load: ordinary warnings
        warnings.simplefilter("always")
        warnings.warn("outside", UserWarning)
    assert [str(w.message) for w in seen] == ["outside"]


def test_warnings_of_a_failed_load_do_not_leak(tmp_path):
    before = (warnings.showwarning, list(warnings.filters))
    with pytest.raises(clraster.SceneError):
        loads(OVERFLOWING + "}", str(tmp_path / "w.wrl"))
    assert (warnings.showwarning, list(warnings.filters)) == before
    assert sys.modules["clraster.scene.files"]._ROUTE["depth"] == 0


def test_confine_must_name_an_existing_folder(tmp_path):
    (tmp_path / "w.wrl").write_text(CUBE)
    for folder in (tmp_path / "missing", tmp_path / "w.wrl", "a\x00b"):
        with pytest.raises(clraster.RenderOptionError, match="give an existing folder"):
            clraster.load(tmp_path / "w.wrl", confine=folder)


def test_text_of_all_inlines_is_held_to_a_total_budget(tmp_path):
    for k in range(3):
        (tmp_path / f"i{k}.wrl.gz").write_bytes(gzip_member(CUBE.encode() + b" " * 1000))
    text = world_with(" ".join(f'WWWInline {{ name "i{k}.wrl.gz" }}' for k in range(3)))
    limits = clraster.LoadLimits(max_total_bytes=len(text) + 2 * (len(CUBE) + 1000) + 10)
    s = loads(text, str(tmp_path / "w.wrl"), limits=limits)
    assert s.n_triangles == 36
    assert len(s.warnings) == 1 and "i2.wrl.gz" in s.warnings[0]
    assert "max_total_bytes" in s.warnings[0]


@pytest.mark.parametrize("stated", [0, 1, 100, 10**9])
@pytest.mark.parametrize("gzipped", [False, True])
def test_file_read_whatever_size_it_states(tmp_path, monkeypatch, stated, gzipped):
    """A file is read into one buffer of the size its descriptor states; a file that turns
    out shorter or longer than that (one being written, a /proc-like file of size 0) is
    still read whole, and the byte budget still counts what it holds."""
    text = "#VRML V1.0 ascii\nSeparator { Cube { } }\n" + "# padding\n" * 2000
    path = tmp_path / "w.wrl"
    path.write_bytes(gzip.compress(text.encode()) if gzipped else text.encode())
    real_fstat = os.fstat

    class Stated:
        def __init__(self, st):
            self.st_mode, self.st_size = st.st_mode, stated
            self.st_dev, self.st_ino = st.st_dev, st.st_ino

    monkeypatch.setattr(files.os, "fstat", lambda fd: Stated(real_fstat(fd)))
    assert files.read_vrml_text(str(path), clraster.LoadLimits()) == text
    assert clraster.load(path).n_triangles == 12
    small = clraster.LoadLimits(max_file_bytes=len(text) - 1)
    with pytest.raises(clraster.errors.BudgetError):
        files.read_vrml_text(str(path), small)
