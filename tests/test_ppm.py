import numpy as np
import pytest

import clraster


def image(h=5, w=7, seed=0):
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


@pytest.mark.parametrize("ascii", [False, True])
def test_round_trip(tmp_path, ascii):
    img = image()
    p = tmp_path / "a.ppm"
    clraster.write_ppm(str(p), img, ascii=ascii)
    assert p.read_bytes()[:2] == (b"P3" if ascii else b"P6")
    assert np.array_equal(clraster.read_ppm(str(p)), img)


def test_ascii_lines_at_most_70_chars(tmp_path):
    p = tmp_path / "a.ppm"
    clraster.write_ppm(str(p), image(20, 31), ascii=True)
    assert max(len(line) for line in p.read_text().splitlines()) <= 70


def test_comments_whitespace_and_maxval(tmp_path):
    p = tmp_path / "c.ppm"
    p.write_bytes(b"P3\n# a comment\n 2 # width\n1\n15\n0 0 0   15 # mid\n 15 15\n")
    img = clraster.read_ppm(str(p))
    assert img.shape == (1, 2, 3)
    assert img[0, 0].tolist() == [0, 0, 0] and img[0, 1].tolist() == [255, 255, 255]
    p6 = tmp_path / "d.ppm"
    p6.write_bytes(b"P6 1 1 65535\n" + np.array([0, 32768, 65535], ">u2").tobytes())
    assert clraster.read_ppm(str(p6))[0, 0].tolist() == [0, 128, 255]


def test_bad_files_raise_typed_errors(tmp_path):
    p = tmp_path / "bad.ppm"
    p.write_bytes(b"P5\n1 1\n255\n\x00")
    with pytest.raises(clraster.ImageFormatError):
        clraster.read_ppm(str(p))
    p.write_bytes(b"P6\n4 4\n255\n\x00\x00")
    with pytest.raises(clraster.ImageFormatError):
        clraster.read_ppm(str(p))
    with pytest.raises(clraster.ImageFormatError):
        clraster.write_ppm(str(p), np.zeros((2, 2), np.uint8))


def test_failed_write_leaves_existing_file(tmp_path):
    p = tmp_path / "keep.ppm"
    p.write_bytes(b"old")
    with pytest.raises(clraster.ImageFormatError):
        clraster.write_ppm(str(p), np.zeros((2, 2, 3), np.float32))
    assert p.read_bytes() == b"old"
    assert [f.name for f in tmp_path.iterdir()] == ["keep.ppm"]
