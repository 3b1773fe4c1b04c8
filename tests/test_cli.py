import json

import numpy as np
import pytest

import clraster
from clraster.images.png import encode_png
from conftest import SCENES, cli


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.wrl")), ids=lambda p: p.name)
def test_cli_renders_every_scene_same_bytes_as_api(renderer, tmp_path, path):
    out = tmp_path / "o.ppm"
    r = cli("render", str(path), "-o", str(out), "--size", "120x90", "--shading", "gouraud")
    assert r.returncode == 0, r.stderr
    frame = renderer.render(clraster.load(path), 120, 90, shading="gouraud")
    assert out.read_bytes() == clraster.images.ppm.encode_ppm(frame.color)


def test_cli_ascii_option(tmp_path):
    out = tmp_path / "o.ppm"
    r = cli("render", str(SCENES / "course_sample.wrl"), "-o", str(out), "--size", "32x24",
            "--ascii")
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:2] == b"P3"


@pytest.mark.parametrize("args", [
    ("render", "missing.wrl", "-o", "x.ppm"),
    ("render", "scenes/course_sample.wrl", "-o", "x.ppm", "--size", "12"),
    ("render", "scenes/course_sample.wrl", "-o", "x.ppm", "--shading", "toon"),
    ("render", "scenes/course_sample.wrl", "-o", "x.ppm", "--near", "3", "--far", "1"),
    ("render", "scenes/course_sample.wrl", "-o", "x.ppm", "--device", "nonexistent"),
    ("render", "scenes/course_sample.wrl"),
])
def test_cli_errors_one_line_exit_2(args):
    r = cli(*args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "Traceback" not in r.stderr


def test_cli_keeps_existing_output_on_error(tmp_path):
    out = tmp_path / "o.ppm"
    out.write_bytes(b"keep")
    bad = tmp_path / "bad.wrl"
    bad.write_text("#VRML V1.0 ascii\nSeparator {")
    assert cli("render", str(bad), "-o", str(out)).returncode == 2
    assert out.read_bytes() == b"keep"


def test_cli_devices():
    r = cli("devices")
    assert r.returncode == 0 and "CPU" in r.stdout


@pytest.mark.parametrize("text", [
    "#VRML V1.0 ascii\nSeparator {\n Material { diffuseColor 1 x 0 }\n}",
    "#VRML V1.0 ascii\nSeparator {\n Coordinate3 { point [ 0 0 0",
    "#VRML V1.0 ascii\nInfo { string \"open",
    "#VRML V2.0 utf8\nShape {}",
    "#VRML V1.0 ascii\nSeparator { USE missing }",
])
def test_cli_broken_files(tmp_path, text):
    bad = tmp_path / "bad.wrl"
    bad.write_text(text)
    out = tmp_path / "o.ppm"
    out.write_bytes(b"keep")
    r = cli("render", str(bad), "-o", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert "bad.wrl:" in lines[0]
    assert out.read_bytes() == b"keep"


def test_cli_warnings_exit_0(tmp_path):
    w = tmp_path / "w.wrl"
    w.write_text("#VRML V1.0 ascii\nFog { }\nCube { }\n")
    r = cli("render", str(w), "-o", str(tmp_path / "o.ppm"), "--size", "32x24")
    assert r.returncode == 0
    assert "warning" in r.stderr and "Fog" in r.stderr


def test_cli_camera_overrides_match_the_api(renderer, tmp_path):
    path = SCENES / "primitives_and_lights.wrl"
    out = tmp_path / "o.png"
    r = cli("render", path, "-o", out, "--size", "96x64", "--camera-position", "6,4,8",
            "--look-at", "0,0.5,0", "--fov", "35", "--fit", "--depth-out", tmp_path / "d.npy",
            "--id-out", tmp_path / "i.npy")
    assert r.returncode == 0, r.stderr
    scene = clraster.load(path)
    cam = clraster.PerspectiveCamera(position=(6, 4, 8), height_angle=np.radians(35))
    frame = renderer.render(scene, 96, 64, camera=cam.look_at((0, 0.5, 0)).fit(scene, 96 / 64))
    assert out.read_bytes() == encode_png(frame.color)
    assert np.array_equal(np.load(tmp_path / "i.npy"), frame.triangle_id)
    assert np.array_equal(np.load(tmp_path / "d.npy"), frame.depth)


def test_cli_orthographic_override(renderer, tmp_path):
    out = tmp_path / "o.ppm"
    r = cli("render", SCENES / "course_sample.wrl", "-o", out, "--size", "64x48",
            "--camera-position", "1,3,10", "--height", "8")
    assert r.returncode == 0, r.stderr
    scene = clraster.load(SCENES / "course_sample.wrl")
    cam = clraster.OrthographicCamera(position=(1, 3, 10), height=8).look_at(scene.origin)
    assert clraster.read_ppm(out).tobytes() == renderer.render(scene, 64, 48,
                                                                camera=cam).color.tobytes()


@pytest.mark.parametrize("args, message", [
    (("--fov", "30", "--height", "2"), "not allowed with"),
    (("--camera-position", "1,2"), "three numbers"),
    (("--fov", "200"), "0 < degrees < 180"),
    (("-o", "x.jpeg", "--ascii"), "ascii"),
    (("-o", "x.gif2"), "unknown image extension"),
])
def test_cli_camera_and_output_errors(tmp_path, args, message):
    out = ("-o", tmp_path / "x.png") if "-o" not in args else ()
    r = cli("render", SCENES / "course_sample.wrl", *out, *args)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_cli_info_text_and_json():
    r = cli("info", SCENES / "primitives_and_lights.wrl")
    assert r.returncode == 0 and "triangles" in r.stdout and "lights" in r.stdout
    r = cli("info", SCENES / "primitives_and_lights.wrl", "--json")

    info = json.loads(r.stdout)
    assert info["triangles"] == clraster.load(SCENES / "primitives_and_lights.wrl").n_triangles
    r = cli("info", "missing.wrl")
    assert r.returncode == 2 and "missing.wrl" in r.stderr
