"""Batches that outlive their workers: a worker process killed under a job (as by the
out-of-memory killer) is replaced and the job runs once more; a job that hangs is stopped
after its timeout and the rest go on; the load budgets reach every worker.

The misbehaving jobs carry a scene stand-in whose unpickling, in the worker process, kills
or stalls that process (or records what the loader was given), then hands the worker a
real scene path."""
import json
import os
import signal
import time

import pytest

import clraster
from clraster import cli as cli_main
from clraster.frames.workers import WorkerPool, local_pool, render_many
from conftest import SCENES, cli

SAMPLE = str(SCENES / "course_sample.wrl")


def _die_unless(marker, scene):
    """In a worker: the first time (no ``marker`` file yet) kill this process as the OOM
    killer would; afterwards give back ``scene``.  marker None: die every time."""
    if marker is None or not os.path.exists(marker):
        if marker is not None:
            open(marker, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)
    return scene


def _stall():
    time.sleep(3600)


def _record_load(record, scene):
    """In a worker: note the keywords the loader is called with, in ``record``."""
    import clraster.scene.vrml as vrml
    real_load = vrml.load

    def recording_load(path, **kwargs):
        with open(record, "w") as f:
            json.dump({"max_triangles": kwargs["limits"].max_triangles,
                       "confine": str(kwargs["limits"].confine)}, f)
        return real_load(path, **kwargs)
    vrml.load = recording_load
    return scene


class Killer:
    def __init__(self, marker=None):
        self.marker = marker

    def __reduce__(self):
        return (_die_unless, (self.marker, SAMPLE))


class Staller:
    def __reduce__(self):
        return (_stall, ())


class LoadRecorder:
    def __init__(self, record):
        self.record = record

    def __reduce__(self):
        return (_record_load, (self.record, SAMPLE))


@pytest.fixture(scope="module")
def pool():
    with local_pool(2) as p:
        yield p


def _job(scene, out, name):
    return clraster.Job(scene, str(out), 24, 18, name=name)


def test_a_killed_worker_is_replaced_and_its_job_retried_once(pool, tmp_path):
    jobs = [_job(SAMPLE, tmp_path / "a.png", "a"),
            _job(Killer(str(tmp_path / "killed-once")), tmp_path / "b.png", "dies once"),
            _job(Killer(), tmp_path / "c.png", "always dies"),
            _job(SAMPLE, tmp_path / "d.png", "d")]
    replaced = pool.replaced
    finished = []
    results = render_many(jobs, pool, on_result=finished.append)
    assert [r.index for r in results] == list(range(4))           # in job order
    assert [r.ok for r in results] == [True, True, False, True], results
    assert "killed by SIGKILL" in results[2].error and "both tries" in results[2].error
    assert pool.replaced - replaced == 3          # once for "dies once", twice for the other
    assert sorted(r.index for r in finished) == list(range(4))
    assert sorted(os.listdir(tmp_path)) == ["a.png", "b.png", "d.png", "killed-once"]
    assert (tmp_path / "b.png").read_bytes() == (tmp_path / "a.png").read_bytes()


def test_a_hanging_job_times_out_and_the_batch_goes_on(pool, tmp_path):
    jobs = [_job(Staller(), tmp_path / "hang.png", "hangs"),
            _job(SAMPLE, tmp_path / "ok.png", "ok"),
            _job(str(tmp_path / "missing.wrl"), tmp_path / "m.png", "missing")]
    start = time.monotonic()
    results = render_many(jobs, pool, timeout=2)
    assert time.monotonic() - start < 10
    assert [r.ok for r in results] == [False, True, False]
    assert "longer than 2 s" in results[0].error
    assert "missing.wrl" in results[2].error and "longer" not in results[2].error
    assert sorted(os.listdir(tmp_path)) == ["ok.png"]


def test_a_timeout_without_a_pool_runs_jobs_in_a_child_process(tmp_path):
    jobs = [{"scene": str(tmp_path / "missing.wrl"), "output": str(tmp_path / "m.png")},
            "not a job: a job file's error",
            _job(Staller(), tmp_path / "hang.png", "hangs")]
    results = render_many(jobs, timeout=2)       # this process would hang: it does not
    assert [r.ok for r in results] == [False, False, False]
    assert "missing.wrl" in results[0].error and "a job file's error" in results[1].error
    assert "longer than 2 s" in results[2].error
    assert os.listdir(tmp_path) == []


def test_load_budgets_reach_the_workers(pool, tmp_path):
    record = tmp_path / "seen.json"
    limits = clraster.LoadLimits(max_triangles=12345, confine=SCENES)
    (result,) = render_many([_job(LoadRecorder(str(record)), tmp_path / "r.png", "r")], pool,
                            limits=limits)
    assert result.ok, result.error
    assert json.loads(record.read_text()) == {"max_triangles": 12345,
                                              "confine": str(SCENES.resolve())}


def test_timeout_needs_workers_it_can_stop(tmp_path):
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(1) as threads:
        with pytest.raises(clraster.RenderOptionError, match="timeout"):
            render_many([SAMPLE], threads, timeout=5)
    for bad in (0, -1, float("nan"), float("inf"), "5"):
        with pytest.raises(clraster.RenderOptionError, match="timeout"):
            render_many([SAMPLE], timeout=bad)
    with pytest.raises(clraster.RenderOptionError, match="processes"):
        WorkerPool(0)


@pytest.mark.parametrize("flags, message", [
    (["--timeout", "0"], "seconds > 0"),
    (["--timeout", "nan"], "seconds > 0"),
    (["--timeout", "5", "--scheduler", "tcp://127.0.0.1:1"], "--timeout"),
    (["--max-triangles", "none"], "positive whole number"),
])
def test_cli_batch_flags_are_checked(tmp_path, capsys, flags, message):
    try:
        status = cli_main.main(["batch", SAMPLE, "--out-dir", str(tmp_path), *flags])
    except SystemExit as exc:                    # refused by the argument parser
        status = exc.code
    assert status == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("clraster: ") and message in line
    assert list(tmp_path.iterdir()) == []


def test_cli_batch_with_a_timeout_and_two_workers(tmp_path):
    r = cli("batch", SAMPLE, SCENES / "primitives_and_lights.wrl", tmp_path / "missing.wrl",
            "--out-dir", tmp_path / "out", "--size", "16x12", "--jobs", "2", "--timeout", "30",
            "--max-triangles", "1000000")
    assert r.returncode == 1, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 2 and "job 3 (missing.wrl) failed" in lines[0]
    assert lines[1].startswith("batch: 2 done, 1 failed")
    assert sorted(os.listdir(tmp_path / "out")) == ["course_sample.png",
                                                    "primitives_and_lights.png"]
