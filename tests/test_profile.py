"""The per-stage profile: frame.stats["ms"] from OpenCL profiling events, and
``clraster render --profile``."""
import math

import numpy as np

import clraster
from clraster.scene import meshes

from conftest import SCENES, cli

STAGES = ["transform", "setup", "bin", "coarse", "raster", "fragments", "shade", "read colour"]


def _scene():
    s = meshes.sphere_scene(2000)
    s.cameras = [clraster.PerspectiveCamera(position=(0.0, 0.0, 3.0))]
    return s


def test_profile_times_every_stage_in_order(renderer):
    s = _scene()
    plain = renderer.render(s, 120, 90)
    frame = renderer.render(s, 120, 90, profile=True)
    ms = frame.stats["ms"]
    assert list(ms) == STAGES + ["frame (host)"]
    assert all(math.isfinite(v) and v >= 0 for v in ms.values())
    device = sum(ms[k] for k in STAGES)
    assert 0 < device <= ms["frame (host)"] * 1.05 + 0.5
    assert "ms" not in plain.stats
    assert np.array_equal(plain.color, frame.color)
    assert np.array_equal(plain.triangle_id, frame.triangle_id)


def test_profile_of_a_supersampled_frame_has_the_resolve_stage(renderer):
    ms = renderer.render(_scene(), 40, 30, samples=4, profile=True).stats["ms"]
    assert list(ms) == STAGES[:7] + ["resolve", "read colour", "frame (host)"]


def test_profile_time_grows_with_the_pixels(renderer):
    """Shade work is per pixel: 64x the pixels take clearly longer (by growth, not absolute;
    the least of 3 renders, so that a pause of the host between markers does not count)."""
    s = _scene()

    def shade_ms(w, h):
        renderer.render(s, w, h, profile=True)
        return min(renderer.render(s, w, h, profile=True).stats["ms"]["shade"]
                   for _ in range(3))
    assert shade_ms(1280, 960) > 4 * shade_ms(160, 120)


def test_cli_render_profile_prints_the_table(tmp_path):
    out = tmp_path / "x.ppm"
    r = cli("render", SCENES / "course_sample.wrl", "-o", out, "--size", "64x48", "--profile")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0].split() == ["stage", "ms"]
    names = [line.rsplit(None, 1)[0].strip() for line in lines[1:]]
    assert names == STAGES + ["frame (host)"]
    assert all(float(line.split()[-1]) >= 0 for line in lines[1:])
    assert out.is_file()
    r = cli("render", SCENES / "course_sample.wrl", "-o", tmp_path / "y.ppm", "--size", "64x48")
    assert r.returncode == 0 and r.stdout.strip() == ""
    assert (tmp_path / "y.ppm").read_bytes() == out.read_bytes()


def _median_table(stdout, what):
    lines = stdout.strip().splitlines()
    assert lines[0] == what
    assert lines[1].split() == ["stage", "ms"]
    names = [line.rsplit(None, 1)[0].strip() for line in lines[2:]]
    assert names[:6] == STAGES[:6] and names[-1] == "frame (host)"
    return [float(line.split()[-1]) for line in lines[2:]]


def test_cli_turntable_and_batch_profile_print_the_median_table(tmp_path):
    scene = SCENES / "course_sample.wrl"
    r = cli("turntable", scene, "-o", tmp_path / "f%03d.ppm", "--frames", "3", "--size",
            "48x32", "--profile", "--quiet")
    assert r.returncode == 0, r.stderr
    assert all(v >= 0 for v in _median_table(r.stdout, "median of 3 frames"))
    r = cli("batch", scene, scene, "--out-dir", tmp_path, "--size", "48x32", "--profile",
            "--quiet")
    assert r.returncode == 0, r.stderr
    assert all(v >= 0 for v in _median_table(r.stdout, "median of 2 jobs"))
    r = cli("turntable", scene, "-o", tmp_path / "g%03d.ppm", "--frames", "2", "--size",
            "48x32", "--quiet")
    assert r.returncode == 0 and r.stdout.strip() == ""
