"""Output files by extension, depth and id maps, notebook display, clraster info."""
import io
import os
import sys

import numpy as np
import pytest

import clraster
from clraster.images import output
from clraster.info import format_info, scene_info
from clraster.images.png import encode_png
from clraster.scene import meshes
from conftest import SCENES

PIL = pytest.importorskip("PIL.Image")


@pytest.fixture(scope="module")
def frame(renderer):
    return renderer.render(meshes.sphere_scene(500), 64, 48)


def test_png_is_lossless_and_readable(frame):
    for img in (frame.color, frame.color[:, :, 0], np.zeros((1, 1, 3), np.uint8)):
        back = np.asarray(PIL.open(io.BytesIO(encode_png(img))))
        assert np.array_equal(back, img)


@pytest.mark.parametrize("ext", [".ppm", ".png", ".jpg", ".bmp", ".tif"])
def test_save_by_extension(frame, tmp_path, ext):
    path = tmp_path / f"img{ext}"
    frame.save(path)
    back = np.asarray(PIL.open(path).convert("RGB"))
    if ext == ".jpg":
        assert np.abs(back.astype(int) - frame.color).mean() < 4
    else:
        assert np.array_equal(back, frame.color)
    # the mode open() would give, not mkstemp's private 0600
    plain = tmp_path / f"plain{ext}"
    plain.write_bytes(b"")
    assert os.stat(path).st_mode & 0o777 == os.stat(plain).st_mode & 0o777


def test_write_image_by_extension(frame, tmp_path):
    clraster.write_image(tmp_path / "w.png", frame.color)
    clraster.write_image(tmp_path / "w.ppm", frame.color, ascii=True)
    assert (tmp_path / "w.png").read_bytes() == encode_png(frame.color)
    assert np.array_equal(clraster.read_ppm(tmp_path / "w.ppm"), frame.color)


def test_ascii_ppm_and_refusals(frame, tmp_path):
    frame.save(tmp_path / "a.ppm", ascii=True)
    assert (tmp_path / "a.ppm").read_bytes()[:2] == b"P3"
    with pytest.raises(clraster.ImageFormatError, match="ascii"):
        frame.save(tmp_path / "a.png", ascii=True)
    with pytest.raises(clraster.ImageFormatError, match="unknown image extension"):
        frame.save(tmp_path / "a.xyz")
    with pytest.raises(clraster.ImageFormatError, match=r"\.pgm .*\.npy"):
        frame.save(tmp_path / "a.png", depth_out=tmp_path / "d.png")


def test_pillow_formats_name_the_extra_when_missing(frame, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "PIL", None)          # import PIL now fails
    with pytest.raises(clraster.ImageFormatError, match=r"clraster\[images\]"):
        frame.save(tmp_path / "a.jpg")
    frame.save(tmp_path / "a.png")                           # PNG needs nothing
    assert not (tmp_path / "a.jpg").exists()


def test_depth_pgm_and_npy(frame, tmp_path):
    frame.save(tmp_path / "c.png", depth_out=tmp_path / "d.pgm", id_out=tmp_path / "i.npy")
    pgm = clraster.images.ppm.read_pgm(tmp_path / "d.pgm")
    drawn = np.isfinite(frame.depth)
    assert pgm.dtype == np.uint16 and pgm.shape == frame.depth.shape
    assert (pgm[~drawn] == output.DEPTH_BACKGROUND).all()
    assert pgm[drawn].min() == 0 and pgm[drawn].max() == output.DEPTH_FARTHEST
    # linear in distance: decode with the header's range and compare
    near, far = frame.depth[drawn].min(), frame.depth[drawn].max()
    decoded = near + pgm[drawn] / output.DEPTH_FARTHEST * (far - near)
    assert np.abs(decoded - frame.depth[drawn]).max() <= (far - near) / output.DEPTH_FARTHEST
    header = (tmp_path / "d.pgm").read_bytes()[:200]
    assert repr(float(near)).encode() in header and repr(float(far)).encode() in header
    ids = np.load(tmp_path / "i.npy")
    assert ids.dtype == np.int32 and np.array_equal(ids, frame.triangle_id)
    frame.save(tmp_path / "c.png", depth_out=tmp_path / "d.npy")
    depth = np.load(tmp_path / "d.npy")
    assert depth.dtype == np.float32 and np.array_equal(depth, frame.depth)


def test_depth_pgm_of_empty_frame(tmp_path):
    empty = np.full((4, 5), np.inf, np.float32)
    (tmp_path / "e.pgm").write_bytes(output.encode_depth("e.pgm", empty))
    assert (clraster.images.ppm.read_pgm(tmp_path / "e.pgm") == output.DEPTH_BACKGROUND).all()


def test_frame_displays_in_notebooks(frame):
    png = frame._repr_png_()
    assert np.array_equal(np.asarray(PIL.open(io.BytesIO(png))), frame.color)


def test_scene_info_counts_and_lists():
    scene = clraster.load(SCENES / "primitives_and_lights.wrl")
    info = scene_info(scene)
    assert info["triangles"] == scene.n_triangles and info["vertices"] == scene.n_vertices
    assert sum(m["triangles"] for m in info["materials"]) == scene.n_triangles
    assert len(info["lights"]) == len(scene.lights) and len(info["cameras"]) == len(scene.cameras)
    assert info["textures"] and info["textures"][0]["triangles"] > 0
    np.testing.assert_allclose(info["bounds"]["min"], scene.bounds()[0], atol=1e-6)
    text = format_info(info)
    for word in ("triangles", "bounds", "cameras", "lights", "materials", "textures", "warnings"):
        assert word in text
