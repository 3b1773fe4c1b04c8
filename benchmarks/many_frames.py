"""Frames per second of a batch: serially in this process, on a local process pool, and on a
Dask LocalCluster of 1 and 2 worker processes (the issue's comparison), same jobs each time.

    pip install '.[pocl,distributed]'
    python benchmarks/many_frames.py [--frames 48] [--size 640x480] [--quick]

Each job writes a PNG, as a batch does.  Two workloads: the shipped `scenes/primitives_and_lights.wrl` (2.5k triangles, a scene file
each worker loads once), and a 300k-triangle sphere sent as arrays (scattered to the Dask
workers once).  Every mode first runs a warm-up batch (worker start, kernel builds), then
the timed one; the table checks that every mode wrote the same bytes as the serial run.
PoCL threads: the serial run uses every core; each of N workers is given cores / N threads
(POCL_MAX_PTHREAD_COUNT), so the modes share the same cores."""
import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import clraster  # noqa: E402
from clraster.values import parse_size  # noqa: E402
from clraster.scene import meshes  # noqa: E402
from clraster.frames.workers import local_pool, render_many  # noqa: E402


def workloads(frames, size, out_dir):
    w, h = size
    small = clraster.load(ROOT / "scenes" / "primitives_and_lights.wrl")
    big = meshes.sphere_scene(300_000)
    big.lights = [clraster.DirectionalLight(direction=(-0.4, -0.5, -1.0))]
    return {
        "file, 2.5k triangles": [
            clraster.Job(str(ROOT / "scenes" / "primitives_and_lights.wrl"),
                         str(out_dir / f"small_{i:03d}.png"), w, h, camera=cam)
            for i, cam in enumerate(clraster.orbit(small, frames, 25, aspect=w / h))],
        "arrays, 300k triangles": [
            clraster.Job(big, str(out_dir / f"big_{i:03d}.png"), w, h, camera=cam)
            for i, cam in enumerate(clraster.orbit(big, frames, 25, aspect=w / h))],
    }


def timed(jobs, executor):
    render_many(jobs, executor)                   # warm-up: workers, kernels, scene uploads
    t0 = time.perf_counter()
    results = render_many(jobs, executor)
    seconds = time.perf_counter() - t0
    if not all(r.ok for r in results):
        raise SystemExit(f"a job failed: {[r.error for r in results if not r.ok][:3]}")
    return seconds, [Path(p).read_bytes() for r in results for p in r.files]


def dask_cluster(workers):
    import distributed
    threads = max(1, (os.cpu_count() or 1) // workers)
    cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40,
                                       env={"POCL_MAX_PTHREAD_COUNT": str(threads)})
    return cluster, distributed.Client(cluster)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--size", type=parse_size, default=(640, 480))
    ap.add_argument("--quick", action="store_true", help="12 frames at 320x240")
    args = ap.parse_args()
    frames, size = (12, (320, 240)) if args.quick else (args.frames, args.size)
    out_dir = Path(tempfile.mkdtemp(prefix="clraster-many-frames-"))
    loads = workloads(frames, size, out_dir)
    print(f"many_frames: {frames} frames of {size[0]}x{size[1]} per workload, "
          f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}\n")
    print("| workload | mode | s | fps | vs serial | same bytes |")
    print("|---|---|---:|---:|---:|---|")
    for name, jobs in loads.items():
        serial_s, reference = timed(jobs, None)
        rows = [("serial, this process", serial_s, True)]
        with local_pool(2) as pool:
            s, images = timed(jobs, pool)
            rows.append(("local pool, 2 processes", s, images == reference))
        for n in (1, 2):
            try:
                cluster, client = dask_cluster(n)
            except ImportError:
                rows.append((f"dask, {n} worker(s): needs clraster[distributed]", None, None))
                continue
            with cluster, client:
                s, images = timed(jobs, client)
            rows.append((f"dask LocalCluster, {n} worker{'s' if n > 1 else ''}", s,
                         images == reference))
        for mode, s, same in rows:
            if s is None:
                print(f"| {name} | {mode} | | | | |")
                continue
            print(f"| {name} | {mode} | {s:.2f} | {frames / s:.1f} | {serial_s / s:.2f}x | "
                  f"{'yes' if same else 'NO'} |")
    shutil.rmtree(out_dir)


if __name__ == "__main__":
    main()
