"""Batches on a Dask LocalCluster of 2 worker processes: the same bytes as a serial run,
kernels and scene uploads made once per worker, failures per job."""
import numpy as np
import pytest

import clraster
from clraster.frames.workers import render_many, worker_stats
from conftest import SCENES, cli

distributed = pytest.importorskip("distributed")

SAMPLE = SCENES / "primitives_and_lights.wrl"


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def _jobs(tmp_path, scene):
    views = clraster.orbit(scene, 10, 20, aspect=64 / 48)
    jobs = [clraster.Job(str(SAMPLE), str(tmp_path / f"v{i}.png"), 64, 48, camera=cam)
            for i, cam in enumerate(views)]
    jobs += [clraster.Job(scene, None, 64, 48, camera=cam) for cam in views[:4]]  # arrays
    jobs.insert(3, clraster.Job(str(SCENES / "missing.wrl"), str(tmp_path / "m.png")))
    return jobs


def test_dask_batch_same_bytes_as_serial(client, tmp_path):
    scene = clraster.load(SAMPLE)
    (tmp_path / "serial").mkdir()
    (tmp_path / "dask").mkdir()
    serial = render_many(_jobs(tmp_path / "serial", scene))
    on_dask = render_many(_jobs(tmp_path / "dask", scene), client)
    assert [r.ok for r in serial] == [r.ok for r in on_dask]
    assert not on_dask[3].ok and "missing.wrl" in on_dask[3].error
    assert sum(r.ok for r in on_dask) == 14
    for a, b in zip(serial, on_dask):
        if a.color is not None:
            assert np.array_equal(a.color, b.color) and np.array_equal(a.depth, b.depth)
            assert np.array_equal(a.triangle_id, b.triangle_id)
    written = sorted(p.name for p in (tmp_path / "serial").iterdir())
    assert written == sorted(p.name for p in (tmp_path / "dask").iterdir()) and len(written) == 10
    for name in written:
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "dask" / name).read_bytes()
    # images sent back and written by the caller: the same bytes again
    (tmp_path / "back").mkdir()
    back = render_many(_jobs(tmp_path / "back", scene), client, write="caller")
    assert all(r.encoded is None for r in back)
    for name in written:
        assert (tmp_path / "back" / name).read_bytes() == (tmp_path / "serial" / name).read_bytes()


def test_dask_workers_keep_their_renderer(client, tmp_path):
    scene = clraster.load(SAMPLE)
    render_many(_jobs(tmp_path, scene), client)
    before = client.gather([client.submit(worker_stats, pure=False, workers=[w])
                            for w in client.scheduler_info()["workers"]])
    render_many(_jobs(tmp_path, scene), client)
    after = client.gather([client.submit(worker_stats, pure=False, workers=[w])
                           for w in client.scheduler_info()["workers"]])
    for b, a in zip(before, after):
        assert a["renderers"] <= 1 and a["builds"] == b["builds"] and a["uploads"] == b["uploads"]


def test_cli_batch_on_a_scheduler_same_bytes(client, tmp_path):
    inputs = [SCENES / "course_sample.wrl", SAMPLE, SCENES / "cube_per_face.wrl",
              tmp_path / "bad.wrl"]
    (tmp_path / "bad.wrl").write_text("#VRML V1.0 ascii\nSeparator { Cube { width one } }")
    serial = cli("batch", *inputs, "--out-dir", tmp_path / "s", "--size", "56x42")
    address = client.scheduler.address
    dask = cli("batch", *inputs, "--out-dir", tmp_path / "d", "--size", "56x42",
               "--scheduler", address)
    assert serial.returncode == dask.returncode == 1, dask.stderr
    assert "bad.wrl:2" in dask.stderr and "batch: 3 done, 1 failed" in dask.stderr
    names = sorted(p.name for p in (tmp_path / "s").iterdir())
    assert len(names) == 3 and names == sorted(p.name for p in (tmp_path / "d").iterdir())
    for n in names:
        assert (tmp_path / "s" / n).read_bytes() == (tmp_path / "d" / n).read_bytes()

