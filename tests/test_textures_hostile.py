"""Texture images and Netpbm files from untrusted input: declared sizes checked against the
budgets and the bytes present before decoding, odd headers and values as ImageFormatError,
decompression bombs refused with a warning, large textures downscaled, SFImage values of
any size."""
import io
import os
import random
import struct
import zlib

import numpy as np
import pytest

import clraster
from clraster.limits import LoadLimits
from clraster.scene.textures import TextureLoadError, load_image, sfimage_to_rgba
from clraster.scene.vrml import loads
from conftest import run_limited

Image = pytest.importorskip("PIL.Image")

HEADER = "#VRML V1.0 ascii\n"


def textured_cube(tmp_path, filename, **load_args):
    return loads(HEADER + f'Separator {{ Texture2 {{ filename "{filename}" }} Cube {{}} }}\n',
                 str(tmp_path / "w.wrl"), **load_args)


def peak_load_code(texture):
    """Python code that loads a cube textured with ``texture`` and prints its warnings and
    its peak memory (KiB)."""
    return ("import resource, sys\nfrom clraster.scene.vrml import loads\n"
            "s = loads('#VRML V1.0 ascii\\nSeparator { Texture2 { filename \"%s\" } Cube {} }',"
            " sys.argv[1])\n"
            "print(s.n_triangles, len(s.textures))\nprint('\\n'.join(s.warnings))\n"
            "print(next(l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM:')))\n" % texture)


# -- decoded-size budget -----------------------------------------------------------------
def test_png_bomb_is_refused_before_decoding(tmp_path):
    im = Image.new("P", (12000, 12000), 0)
    im.putpalette([0, 0, 0, 255, 0, 0])
    im.save(tmp_path / "bomb.png", optimize=True)
    del im
    assert (tmp_path / "bomb.png").stat().st_size < 200_000
    proc = run_limited(["-c", peak_load_code("bomb.png"), tmp_path / "w.wrl"], timeout=10)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-2000:]
    counts, warning, peak_kib = proc.stdout.strip().splitlines()
    assert counts == "12 0"
    assert "bomb.png" in warning and "12000x12000" in warning and "max_texture_pixels" in warning
    assert "DecompressionBomb" not in proc.stdout
    assert int(peak_kib) < 400_000, f"peak {int(peak_kib) >> 10} MiB"


def png_header_only(width, height):
    """A PNG whose header declares width x height (8-bit grey) and whose data is a few
    bytes: enough for Pillow to read the size, never to decode."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(
            ">I", zlib.crc32(kind + data))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height,
                                                             8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\x00" * 16)) + chunk(b"IEND", b""))


def test_pillow_decompression_bomb_is_a_warning_and_pillow_is_left_alone(tmp_path):
    (tmp_path / "huge.png").write_bytes(png_header_only(20000, 20000))
    limit = Image.MAX_IMAGE_PIXELS
    s = textured_cube(tmp_path, "huge.png", limits=LoadLimits(max_texture_pixels=1 << 30))
    assert s.n_triangles == 12 and not s.textures
    assert len(s.warnings) == 1 and "decompression-bomb" in s.warnings[0]
    assert Image.MAX_IMAGE_PIXELS == limit
    # Pillow's own warning (past MAX_IMAGE_PIXELS, under twice it) gives way to the budget's
    (tmp_path / "big.png").write_bytes(png_header_only(10000, 10000))
    s = textured_cube(tmp_path, "big.png")
    assert len(s.warnings) == 1 and "max_texture_pixels" in s.warnings[0]


def test_ppm_header_claiming_a_huge_size(tmp_path):
    p = tmp_path / "huge.ppm"
    p.write_bytes(b"P6\n20000 20000\n255\n" + b"\x00" * 300)
    s = textured_cube(tmp_path, "huge.ppm")
    assert s.n_triangles == 12 and not s.textures and "max_texture_pixels" in s.warnings[0]
    # past the budget's check, the bytes present are checked before allocating
    s = textured_cube(tmp_path, "huge.ppm", limits=LoadLimits(max_texture_pixels=1 << 30,
                                                               max_total_texture_pixels=1 << 30))
    assert "raster is 300 bytes" in s.warnings[0]
    with pytest.raises(clraster.ImageFormatError, match="raster is 300 bytes"):
        clraster.read_ppm(p)
    p.write_bytes(b"P3\n20000 20000\n255\n1 2 3\n")
    with pytest.raises(clraster.ImageFormatError, match="cannot hold"):
        clraster.read_ppm(p)


def test_large_texture_is_downscaled_with_a_warning(tmp_path):
    rng = np.random.default_rng(5)
    rgb = rng.integers(0, 256, (5, 7, 3), np.uint8)
    clraster.write_ppm(tmp_path / "t.ppm", rgb)
    s = textured_cube(tmp_path, "t.ppm", limits=LoadLimits(max_texture_edge_px=3))
    (tex,) = s.textures
    assert tex.image.shape == (2, 3, 4)                      # factor 3: ceil(5/3), ceil(7/3)
    assert len(s.warnings) == 1 and "7x5 texels downscaled to 3x2" in s.warnings[0]
    flipped = rgb[::-1].astype(float)                        # texture row 0 = bottom
    for r, c in [(0, 0), (1, 2), (0, 2), (1, 0)]:
        block = flipped[3 * r:3 * r + 3, 3 * c:3 * c + 3].reshape(-1, 3)
        assert np.array_equal(tex.image[r, c, :3], np.floor(block.mean(axis=0) + 0.5))
    assert (tex.image[..., 3] == 255).all()
    again = textured_cube(tmp_path, "t.ppm", limits=LoadLimits(max_texture_edge_px=3))
    assert np.array_equal(again.textures[0].image, tex.image)


def test_device_sized_texture_is_downscaled_within_the_memory_cap(tmp_path):
    (tmp_path / "wide.ppm").write_bytes(b"P6\n9000 4\n255\n" + bytes(9000 * 4 * 3))
    proc = run_limited(["-c", peak_load_code("wide.ppm"), tmp_path / "w.wrl"], timeout=10)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-2000:]
    counts, warning, _ = proc.stdout.strip().splitlines()
    assert counts == "12 1" and "9000x4 texels downscaled to 4500x2" in warning


def test_jpeg_past_the_budget_is_decoded_at_a_reduced_scale(tmp_path):
    Image.new("RGB", (400, 400), (200, 10, 10)).save(tmp_path / "t.jpg", quality=95)
    limits = LoadLimits(max_texture_pixels=100 * 100, max_texture_edge_px=100)
    rgba, comps = load_image(tmp_path / "t.jpg", limits)
    assert rgba.shape == (100, 100, 4) and comps == 3
    assert abs(int(rgba[50, 50, 0]) - 200) < 8


# -- broken image files ------------------------------------------------------------------
def png_bytes(size=(6, 5)):
    buf = io.BytesIO()
    Image.new("RGB", size, (1, 2, 3)).save(buf, "PNG")
    return buf.getvalue()


def test_broken_images_are_warnings(tmp_path):
    good = png_bytes()
    cases = {"truncated.png": good[:len(good) // 2], "empty.png": b"",
             "header.png": good[:30], "text.png": b"hello, not an image\n",
             "bad crc.png": good[:40] + bytes([good[40] ^ 0xFF]) + good[41:],
             # formats Pillow hands to other programs are not read
             "eps.png": b"%!PS-Adobe-3.0 EPSF-3.0\n%%BoundingBox: 0 0 4 4\nshowpage\n"}
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        s = textured_cube(tmp_path, name)
        assert s.n_triangles == 12 and not s.textures, name
        assert len(s.warnings) == 1 and name in s.warnings[0], (name, s.warnings)
    assert "not an image format" in s.warnings[0]      # EPS: not even opened by Pillow


def test_pillow_warnings_become_scene_warnings_naming_the_texture(tmp_path):
    """An APNG animation-control chunk that claims 0 frames makes Pillow warn."""
    good = png_bytes()
    ihdr_end = 8 + 8 + 13 + 4
    actl = struct.pack(">II", 0, 0)
    chunk = struct.pack(">I", 8) + b"acTL" + actl + struct.pack(">I", zlib.crc32(b"acTL" + actl))
    (tmp_path / "anim.png").write_bytes(good[:ihdr_end] + chunk + good[ihdr_end:])
    code = peak_load_code("anim.png")
    proc = run_limited(["-c", code, tmp_path / "w.wrl"], timeout=10)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    assert lines[0] == "12 1"
    assert any("anim.png" in line and "UserWarning" in line and "APNG" in line
               for line in lines[1:-1]), lines


# -- PPM / PGM reading -------------------------------------------------------------------
@pytest.mark.parametrize("data", [
    b"P6\n1 1\n0\n\x00\x00\x00", b"P6\n1 1\n65536\n" + b"\x00" * 6,
    b"P6\n0 1\n255\n", b"P6\n1 0\n255\n", b"P6\n99999999999 99999999999\n255\n\x00",
    b"P6\n-1 1\n255\n\x00\x00\x00", b"P6\n1.5 1\n255\n\x00\x00\x00", b"P6\n1 1",
    b"P6\n1", b"", b"P6", b"P6\n2 2\n255\n" + b"\x00" * 11, b"P6\n1 1\n255x\x00\x00\x00",
    b"P6\n1 1\n15\n\x10\x00\x00", b"P6\n1 1\n300\n\x00\x00\x00", b"P7\n1 1\n255\n\x00" * 3,
    b"P3\n1 1\n255\n99999999999999999999 0 0\n", b"P3\n1 1\n255\n" + b"9" * 5000 + b" 0 0\n",
    b"P3\n1 1\n255\n-1 0 0\n", b"P3\n1 1\n255\n1_0 0 0\n", b"P3\n1 1\n255\n0x1 0 0\n",
    b"P3\n1 1\n255\n256 0 0\n", b"P3\n2 1\n255\n1 2 3 4 5\n", b"P3\n1 1\n255\n1 2 \xff\n",
    b"P3\n" + b"9" * 5000 + b" 1\n255\n1 2 3\n",
])
def test_malformed_ppm_is_an_image_format_error(tmp_path, data):
    p = tmp_path / "bad.ppm"
    p.write_bytes(data)
    with pytest.raises(clraster.ImageFormatError) as info:
        clraster.read_ppm(p)
    assert str(p) in str(info.value)


@pytest.mark.parametrize("data, first", [
    (b"P6#c\n1#c\n1#c\n255\n\x01\x02\x03", [1, 2, 3]),
    (b"P6 1 1 255#comment\n\x01\x02\x03", [1, 2, 3]),
    (b"P6\n1 1\n255\n\x0a\x0d\x20", [10, 13, 32]),             # raster bytes that look like text
    (b"P6\n1 1\n1000\n\x03\xe8\x00\x00\x01\xf4", [255, 0, 128]),
    (b"P3 1 1 255 1#c\n2 #c\n 3", [1, 2, 3]),
    (b"P3\n1 1\n255\n001 02 3\n", [1, 2, 3]),
])
def test_unusual_but_valid_ppm(tmp_path, data, first):
    p = tmp_path / "ok.ppm"
    p.write_bytes(data)
    assert clraster.read_ppm(p)[0, 0].tolist() == first


@pytest.mark.parametrize("chunk_bytes", [5, 16, 4096])
def test_p3_is_read_in_chunks(tmp_path, monkeypatch, chunk_bytes):
    monkeypatch.setattr(clraster.images.ppm, "_P3_CHUNK_BYTES", chunk_bytes)
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (30, 70, 3), np.uint8)
    text = " ".join(map(str, img.reshape(-1).tolist())).replace(" 1", "\n# note 1\n1")
    p = tmp_path / "big.ppm"
    p.write_bytes(b"P3\n# big\n70 30\n255\n" + text.encode() + b"\n# end\n")
    assert np.array_equal(clraster.read_ppm(p), img)


@pytest.mark.parametrize("data", [b"P5\n1 1\n0\n\x00", b"P5\n2 2\n65535\n\x00\x00",
                                  b"P5\n1 1\n1000\n\xff\xff", b"P6\n1 1\n255\n\x00\x00\x00",
                                  b"P5 1 1 255"])
def test_malformed_pgm_is_an_image_format_error(tmp_path, data):
    p = tmp_path / "bad.pgm"
    p.write_bytes(data)
    with pytest.raises(clraster.ImageFormatError):
        clraster.read_pgm(p)


def test_pgm16_round_trip_and_8_bit(tmp_path):
    p = tmp_path / "d.pgm"
    vals = np.array([[0, 1, 65535], [256, 4095, 7]], np.uint16)
    p.write_bytes(clraster.images.ppm.encode_pgm16(vals, "depth\nnote"))
    got = clraster.read_pgm(p)
    assert got.dtype == np.uint16 and np.array_equal(got, vals)
    p.write_bytes(b"P5\n2 1\n255\n\x05\x06")
    assert clraster.read_pgm(p).tolist() == [[5, 6]]


def test_mutated_netpbm_files_only_raise_image_format_errors(tmp_path):
    rng = random.Random(10)
    img = np.arange(4 * 3 * 3, dtype=np.uint8).reshape(4, 3, 3)
    seeds = [clraster.images.ppm.encode_ppm(img), clraster.images.ppm.encode_ppm(img, ascii=True),
             clraster.images.ppm.encode_pgm16(np.arange(12).reshape(3, 4))]
    p = tmp_path / "m.pnm"
    outcomes = set()
    for _ in range(600):
        data = bytearray(rng.choice(seeds))
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(data))
            op = rng.randrange(3)
            if op == 0:
                data[i] = rng.randrange(256)
            elif op == 1:
                data[i:i] = rng.choice([b"9" * rng.randint(1, 30), b"#", b"\n", b"-", b" "])
            else:
                del data[i:i + rng.randint(1, 8)]
        p.write_bytes(bytes(data))
        for read in (clraster.read_ppm, clraster.read_pgm):
            try:
                read(p)
                outcomes.add("read")
            except clraster.ImageFormatError:
                outcomes.add("error")
    assert outcomes == {"read", "error"}


def test_read_ppm_refuses_what_is_not_a_regular_file(tmp_path):
    fifo = tmp_path / "f.ppm"
    os.mkfifo(fifo)
    code = ("import sys, clraster\n"
            "for p in sys.argv[1:]:\n"
            "    try:\n        clraster.read_ppm(p)\n"
            "    except clraster.ImageFormatError as e:\n        print(e)\n")
    proc = run_limited(["-c", code, fifo, "/dev/zero", tmp_path, tmp_path / "none.ppm"],
                       timeout=10)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 4
    assert "not a regular file" in lines[0] and "not a regular file" in lines[1]
    assert "cannot read" in lines[3]


# -- SFImage -----------------------------------------------------------------------------
def test_sfimage_values_of_any_size_are_masked():
    rgba = sfimage_to_rgba(2, 1, 3, [(1 << 70) | 0xFF0000, -1])
    assert rgba[0, 0].tolist() == [255, 0, 0, 255] and rgba[0, 1].tolist() == [255] * 4
    rgba = sfimage_to_rgba(1, 1, 4, [10 ** 5000 - 1])
    assert rgba.shape == (1, 1, 4)
    v = (10 ** 5000 - 1) & 0xFFFFFFFF
    assert rgba[0, 0].tolist() == [v >> 24, (v >> 16) & 255, (v >> 8) & 255, v & 255]
    assert sfimage_to_rgba(1, 1, 2, np.array([0x1234], np.int64))[0, 0].tolist() == \
        [0x12, 0x12, 0x12, 0x34]


@pytest.mark.parametrize("args", [(100000, 100000, 3, [1, 2, 3]), (2, 2, 3, [1, 2, 3]),
                                  (1, 1, 5, [1]), (0, 1, 3, []), (1, 1, 3, [float("nan")]),
                                  (-1, -1, 1, [1])])
def test_sfimage_size_is_checked_against_the_values(args):
    with pytest.raises(TextureLoadError):
        sfimage_to_rgba(*args)


def test_sfimage_past_the_edge_is_downscaled():
    import warnings
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        rgba = sfimage_to_rgba(6, 1, 1, [0, 10, 20, 30, 40, 50],
                               limits=LoadLimits(max_texture_edge_px=2))
    assert rgba[..., 0].tolist() == [[10, 40]]
    assert len(seen) == 1 and "downscaled" in str(seen[0].message)
