"""Turntables, batches, render_many and progress lines (the CLI in subprocesses)."""
import json
import os
import pty
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import clraster
from clraster.images.png import encode_png
from clraster.frames.turntable import render_turntable
from clraster.frames.workers import render_many, worker_stats
from conftest import ROOT, SCENES, cli, cli_env

SAMPLE = SCENES / "primitives_and_lights.wrl"


def test_turntable_60_frames_640x480_uploads_once_builds_once(renderer, tmp_path):
    scene = clraster.load(SAMPLE)                     # a new Scene: not on the device yet
    summary = render_turntable(renderer, scene, str(tmp_path / "f_%03d.png"), 60, 640, 480,
                               elevation_deg=25)
    assert summary["frames"] == 60 and summary["uploads"] == 1
    assert summary["uploads_after_first"] == 0 and summary["builds_after_first"] == 0
    assert sorted(os.listdir(tmp_path)) == [f"f_{i:03d}.png" for i in range(60)]
    cams = clraster.orbit(scene, 60, 25, aspect=640 / 480)
    for i in (0, 17, 59):                             # the files are the orbit's frames
        frame = renderer.render(scene, 640, 480, camera=cams[i])
        assert (tmp_path / f"f_{i:03d}.png").read_bytes() == encode_png(frame.color)
    first, half = (tmp_path / "f_000.png").read_bytes(), (tmp_path / "f_030.png").read_bytes()
    assert first != half


def test_cli_turntable_reports_reuse(tmp_path):
    r = cli("turntable", SAMPLE, "-o", tmp_path / "t_%02d.ppm", "--frames", "6", "--size",
            "80x60", "--depth-out", tmp_path / "d_%02d.pgm")
    assert r.returncode == 0, r.stderr
    assert "after the first frame: 0 uploads, 0 builds" in r.stderr
    assert len(list(tmp_path.glob("t_*.ppm"))) == 6 and len(list(tmp_path.glob("d_*.pgm"))) == 6
    assert "\r" not in r.stderr and "frames 6/6" not in r.stderr     # a pipe: no progress
    bad = cli("turntable", SAMPLE, "-o", tmp_path / "no_field.png", "--frames", "2")
    assert bad.returncode == 2 and "printf field" in bad.stderr


def _run_on_terminal(*args):
    """Run the CLI with stderr on a pseudo-terminal; return what the terminal showed."""
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "clraster", *map(str, args)],
                            stdout=subprocess.DEVNULL, stderr=slave, env=cli_env(), cwd=ROOT)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:                  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    assert proc.wait() == 0
    return b"".join(chunks).decode()


def test_progress_on_a_terminal_and_not_with_quiet(tmp_path):
    shown = _run_on_terminal("turntable", SAMPLE, "-o", tmp_path / "p_%02d.png", "--frames",
                             "5", "--size", "64x48")
    assert "\rframes 5/5" in shown and "fps" in shown and "turntable: 5 frames" in shown
    quiet = _run_on_terminal("turntable", SAMPLE, "-o", tmp_path / "q_%02d.png", "--frames",
                             "5", "--size", "64x48", "--quiet")
    assert "frames" not in quiet and "\r" not in quiet
    batch = _run_on_terminal("batch", SAMPLE, SCENES / "course_sample.wrl", "--out-dir",
                             tmp_path / "b", "--size", "32x24")
    assert "\rjobs 2/2" in batch and "batch: 2 done, 0 failed" in batch


def _write_jobs(tmp_path):
    jobs = {"defaults": {"size": "72x54"}, "jobs": [
        {"scene": str(SAMPLE), "output": "a.png", "camera_position": "6,3,6", "fit": True},
        {"scene": str(SAMPLE), "output": "b.ppm", "shading": "gouraud",
         "camera": {"position": [0, 8, 0.1], "look_at": [0, 0, 0], "fov": 50},
         "depth_out": "b_depth.pgm", "id_out": "b_id.npy"},
        {"scene": "missing.wrl", "output": "c.png"},
        {"scene": str(SAMPLE), "output": "d.png", "colour": "red"},
        {"scene": str(SCENES / "course_sample.wrl"), "width": 40, "height": 30,
         "samples": 4},
    ]}
    path = tmp_path / "jobs.json"
    path.write_text(json.dumps(jobs))
    return path


def test_cli_batch_reports_failures_and_goes_on(renderer, tmp_path):
    path = _write_jobs(tmp_path)
    out = tmp_path / "out"
    r = cli("batch", path, "--out-dir", out)
    assert r.returncode == 1, r.stderr
    lines = r.stderr.strip().splitlines()
    assert any("job 3" in ln and "missing.wrl" in ln for ln in lines), r.stderr
    assert any("job 4" in ln and "colour" in ln for ln in lines), r.stderr
    assert lines[-1].startswith("batch: 3 done, 2 failed")
    assert sorted(p.name for p in out.iterdir()) == ["a.png", "b.ppm", "b_depth.pgm",
                                                     "b_id.npy", "course_sample.png"]
    scene = clraster.load(SAMPLE)
    cam = clraster.frames.camera_spec.CameraSpec(position=(6, 3, 6), fit=True).resolve(scene, 72 / 54)
    assert (out / "a.png").read_bytes() == encode_png(renderer.render(scene, 72, 54,
                                                                      camera=cam).color)
    small = renderer.render(clraster.load(SCENES / "course_sample.wrl"), 40, 30, samples=4)
    assert (out / "course_sample.png").read_bytes() == encode_png(small.color)
    # two local worker processes write the same bytes
    out2 = tmp_path / "out2"
    r2 = cli("batch", path, "--out-dir", out2, "--jobs", "2")
    assert r2.returncode == 1, r2.stderr
    for p in out.iterdir():
        assert (out2 / p.name).read_bytes() == p.read_bytes(), p.name


def test_cli_batch_of_scenes_and_csv(tmp_path):
    (tmp_path / "x").mkdir()
    twin = tmp_path / "x" / "course_sample.wrl"
    twin.write_text((SCENES / "course_sample.wrl").read_text())
    csv_path = tmp_path / "views.csv"
    csv_path.write_text("scene,output,camera_position,fov,shading\n"
                        f"{SCENES / 'course_sample.wrl'},v1.ppm,\"5,5,5\",30,flat\n"
                        f"{SCENES / 'course_sample.wrl'},v2.ppm,,,\n")
    r = cli("batch", SCENES / "course_sample.wrl", tmp_path / "x", csv_path, "--out-dir",
            tmp_path / "o", "--size", "32x24", "--format", "ppm")          # x/: a folder
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in (tmp_path / "o").iterdir())
    assert names == ["course_sample.ppm", "course_sample_2.ppm", "v1.ppm", "v2.ppm"]
    o = tmp_path / "o"
    assert (o / "course_sample.ppm").read_bytes() == (o / "course_sample_2.ppm").read_bytes()
    assert (o / "v2.ppm").read_bytes() == (o / "course_sample.ppm").read_bytes()
    assert (o / "v1.ppm").read_bytes() != (o / "v2.ppm").read_bytes()
    assert clraster.read_ppm(o / "v1.ppm").shape == (24, 32, 3)


def test_render_many_in_order_with_threads_and_failures():
    scene = clraster.load(SAMPLE)
    jobs = [clraster.Job(scene, width=48, height=36, camera=cam)
            for cam in clraster.orbit(scene, 6, 30, aspect=48 / 36)]
    jobs.insert(2, {"scene": "nowhere.wrl"})
    jobs.insert(4, clraster.Job(scene, width=48, height=36, options={"shading": "toon"}))
    serial = render_many(jobs)
    assert [r.ok for r in serial] == [True, True, False, True, False, True, True, True]
    assert "nowhere.wrl" in serial[2].error and "toon" in serial[4].error
    with ThreadPoolExecutor(2) as pool:
        threaded = render_many(jobs, pool)
    # both threads used this process's one renderer, and uploaded the scene once
    stats = worker_stats()
    assert stats["renderers"] == 1 and stats["scenes"] >= 1
    uploads = stats["uploads"]
    with ThreadPoolExecutor(2) as pool:
        render_many(jobs, pool)
    assert worker_stats()["uploads"] == uploads
    assert [r.index for r in threaded] == list(range(len(jobs)))
    for a, b in zip(serial, threaded):
        assert a.ok == b.ok
        if a.ok:
            assert np.array_equal(a.color, b.color) and np.array_equal(a.depth, b.depth)
    assert not np.array_equal(serial[0].color, serial[1].color)


def test_cli_batch_refuses_two_jobs_writing_one_file(tmp_path):
    path = tmp_path / "dup.json"
    path.write_text(json.dumps([{"scene": str(SAMPLE), "output": "same.png", "size": "16x12"},
                                {"scene": str(SAMPLE), "output": "same.png", "size": "16x12",
                                 "shading": "flat"}]))
    r = cli("batch", path, "--out-dir", tmp_path)
    assert r.returncode == 1 and "also written by job 1" in r.stderr, r.stderr
    assert "batch: 1 done, 1 failed" in r.stderr


def test_job_files_as_spreadsheets_and_scripts_write_them(tmp_path):
    (tmp_path / "bom.csv").write_text("\ufeffscene,size\r\n" + str(SAMPLE) + ",20x10\r\n",
                                      encoding="utf-8")
    (job,) = clraster.load_jobs(tmp_path / "bom.csv")
    assert (job.width, job.height) == (20, 10)
    (tmp_path / "list.json").write_text(json.dumps([{"scene": str(SAMPLE), "size": [30, 20]}]))
    (job,) = clraster.load_jobs(tmp_path / "list.json")
    assert (job.width, job.height) == (30, 20)


def test_job_file_errors_are_per_job(tmp_path):
    path = _write_jobs(tmp_path)
    jobs = clraster.load_jobs(path)
    assert isinstance(jobs[3], str) and "colour" in jobs[3]
    assert all(isinstance(j, clraster.Job) for k, j in enumerate(jobs) if k != 3)
    assert jobs[0].width == 72 and jobs[4].width == 40
    (tmp_path / "broken.json").write_text("[{")
    with pytest.raises(clraster.RenderOptionError, match="broken.json:1"):
        clraster.load_jobs(tmp_path / "broken.json")


def test_render_many_on_a_process_pool_sends_array_scenes_once(tmp_path, monkeypatch):
    import tempfile
    from clraster.frames.workers import local_pool
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))    # where scenes are spilled
    scene = clraster.load(SAMPLE)
    jobs = [clraster.Job(scene, width=40, height=30, camera=cam)
            for cam in clraster.orbit(scene, 4, 10, aspect=4 / 3)]
    with local_pool(2) as pool:
        pooled = render_many(jobs, pool)
    serial = render_many(jobs)
    assert all(r.ok for r in pooled)
    for a, b in zip(serial, pooled):
        assert np.array_equal(a.color, b.color) and np.array_equal(a.triangle_id, b.triangle_id)
    assert list(tmp_path.iterdir()) == []                      # the spilled scene is removed


def test_installed_console_script(tmp_path):
    script = os.path.join(os.path.dirname(sys.executable), "clraster")
    if not os.path.exists(script):
        pytest.skip("clraster is not installed in this environment (pip install .)")
    run = [script, "render", SCENES / "course_sample.wrl", "-o", tmp_path / "c.png", "--size",
           "32x24"]
    r = subprocess.run(list(map(str, run)), capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "c.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = subprocess.run([script, "info", str(SCENES / "course_sample.wrl")], capture_output=True,
                       text=True, cwd=tmp_path)
    assert r.returncode == 0 and "triangles" in r.stdout
