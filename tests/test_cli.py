import os
import subprocess
import sys

import numpy as np
import pytest

import clraster
from conftest import ROOT, SCENES


def cli(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "clraster", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT)


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.wrl")), ids=lambda p: p.name)
def test_cli_renders_every_scene_same_bytes_as_api(renderer, tmp_path, path):
    out = tmp_path / "o.ppm"
    r = cli("render", str(path), "-o", str(out), "--size", "120x90", "--shading", "gouraud")
    assert r.returncode == 0, r.stderr
    frame = renderer.render(clraster.load(path), 120, 90, shading="gouraud")
    assert out.read_bytes() == clraster.ppm.encode_ppm(frame.color)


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
