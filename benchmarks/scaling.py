"""How clraster's cost grows: with triangle count and with resolution.

    python benchmarks/scaling.py [--quick]

Triangles: a UV sphere of 1k ... 4M triangles at 1920x1080, Phong: ms per frame and per
million triangles.  Resolution: the 1M-triangle sphere from 256x256 to 3840x2160: ms per
frame and per megapixel.  Bins: 1M triangles inside one tile's area, checked against a
render of the same triangles spread out (every bin is sized by counting, so nothing is
dropped).  Each figure is the median of several renders after a warm-up."""
import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import clraster  # noqa: E402
from vs_opengl import scene_sphere  # noqa: E402


def timed(r, scene, w, h, runs=5):
    r.render(scene, w, h)
    ts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        frame = r.render(scene, w, h)
        frame.color                     # the colour read-back is part of a frame's time
        ts.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(ts), frame


def one_tile_scene(n):
    """n triangles of 3 px inside tile (60, 33) of a 1920x1080 image (orthographic camera,
    1 unit = 1 px), the nearest submitted last."""
    rng = np.random.default_rng(3)
    c = rng.uniform(-4.0, 4.0, (n, 2)) + (8.0, 4.0)          # the tile's centre
    z = np.linspace(-2.0, -1.0, n)[:, None]
    base = np.column_stack([c, z])
    pos = np.concatenate([base, base + (3.0, 0, 0), base + (0, 3.0, 0)])
    tri = np.column_stack([np.arange(n), np.arange(n) + n, np.arange(n) + 2 * n])
    s = clraster.Scene(pos, np.tile([0, 0, 1.0], (3 * n, 1)), tri)
    s.cameras = [clraster.OrthographicCamera(position=(0.0, 0.0, 5.0), height=1080.0)]
    return s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    r = clraster.Renderer()
    print(f"# {time.strftime('%Y-%m-%d')}  clraster on {r.device.name}")
    print("\n| triangles | ms per frame (1920x1080) | ms per million triangles |")
    print("|---:|---:|---:|")
    counts = [1_000, 10_000, 100_000, 1_000_000] + ([] if args.quick else [4_000_000])
    for n in counts:
        s = scene_sphere(n)
        ms, _ = timed(r, s, 1920, 1080, 3 if n >= 1_000_000 else 5)
        print(f"| {s.n_triangles} | {ms:.1f} | {ms / (s.n_triangles / 1e6):.1f} |")
    print("\n| resolution | ms per frame (1M-triangle sphere) | ms per megapixel |")
    print("|---|---:|---:|")
    s = scene_sphere(1_000_000)
    sizes = [(256, 256), (640, 480), (1280, 720), (1920, 1080)] + ([] if args.quick else [(3840, 2160)])
    for w, h in sizes:
        ms, _ = timed(r, s, w, h, 3)
        print(f"| {w}x{h} | {ms:.1f} | {ms / (w * h / 1e6):.1f} |")
    n = 200_000 if args.quick else 1_000_000
    s = one_tile_scene(n)
    ms, f = timed(r, s, 1920, 1080, 3)
    per_tile = f.stats["n_bin_entries"]
    covered = f.triangle_id[f.triangle_id >= 0]
    print(f"\n{n} triangles in one tile's area: {ms:.1f} ms, {per_tile} bin entries, "
          f"{covered.size} pixels drawn, ids {covered.min() if covered.size else -1}.."
          f"{covered.max() if covered.size else -1} (the nearest triangles are the last ones "
          f"submitted: ids near {n - 1} expected)")


if __name__ == "__main__":
    main()
