"""Triangulating polygons of many corners: the cost grows near n log n, and the triangles
tile the polygon exactly (same area, no overlap, none outside, all wound like it)."""
import time

import numpy as np
import pytest

from clraster.scene import triangulate as tg
from conftest import run_limited


def star(n):
    """Spikes: corners on radii 1 and 0.4 by turns."""
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = np.where(np.arange(n) % 2, 0.4, 1.0)
    return np.column_stack([r * np.cos(ang), r * np.sin(ang)])


def wobbly(n, seed=0):
    """A circle whose radius wobbles by a fraction of the corner spacing: about half its
    corners are reflex."""
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1 + 0.2 / np.sqrt(n) * np.random.default_rng(seed).uniform(-1, 1, n)
    return np.column_stack([r * np.cos(ang), r * np.sin(ang)])


def comb(n):
    """A base with (n - 2) / 4 long thin teeth."""
    teeth = max(1, (n - 2) // 4)
    pts = [(0.0, 0.0), (2.0 * teeth, 0.0)]
    for i in range(teeth - 1, -1, -1):
        pts += [(2 * i + 1.0, 1.0), (2 * i + 1.0, 10.0), (2 * i + 0.5, 10.0), (2 * i + 0.5, 1.0)]
    return np.array(pts)


def random_star(n, rng):
    """Corners at random angles and radii round the origin: star-shaped, deeply concave."""
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(0.2, 1.0, n)
    return np.column_stack([r * np.cos(ang), r * np.sin(ang)])


def spiral(n):
    """A strip wound up to three times: its ears are only at its two ends."""
    turns = max(0.5, min(3.0, n / 60))
    t = np.linspace(0, turns * 2 * np.pi, n // 2)
    outer = np.column_stack([(1.5 + t) * np.cos(t), (1.5 + t) * np.sin(t)])
    inner = np.column_stack([(1.0 + t) * np.cos(t), (1.0 + t) * np.sin(t)])
    return np.concatenate([outer, inner[::-1]])


def holed(n):
    """A square with a square hole, joined by a bridge whose two ends repeat a corner (as
    MGF converters write holes); straight runs of corners along every side."""
    k = max(2, n // 8)
    s = np.linspace(0, 1, k, endpoint=False)
    z, one = np.zeros(k), np.ones(k)
    outer = np.concatenate([np.c_[4 * s, z], np.c_[4 * one, 4 * s],
                            np.c_[4 - 4 * s, 4 * one], np.c_[z, 4 - 4 * s]])
    hole = np.concatenate([np.c_[one, 1 + 2 * s], np.c_[1 + 2 * s, 3 * one],
                           np.c_[3 * one, 3 - 2 * s], np.c_[3 - 2 * s, one]])   # clockwise
    return np.concatenate([outer, outer[:1], hole, hole[:1]])


def as_face(p2, rng=None):
    """(coordIndex, positions) of one face with corners p2, turned and moved in 3-D."""
    pts = np.column_stack([p2, np.zeros(len(p2))])
    if rng is not None:
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        pts = pts @ q * np.sign(np.linalg.det(q)) + rng.normal(0, 3, 3)
    return np.r_[np.arange(len(p2)), -1], pts


def best_time(fn, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


SHAPES = {"star": star, "comb": comb, "wobbly": wobbly}


@pytest.mark.parametrize("shape", SHAPES)
def test_cost_grows_near_n_log_n(shape):
    """10x the corners costs well under 100x the time (ear_clip alone: about 1000x)."""
    times = {}
    for n in (1000, 10000):
        index, positions = as_face(SHAPES[shape](n))
        times[n] = best_time(lambda: tg.triangulate(index, positions), 5 if n == 1000 else 3)
    assert times[10000] / times[1000] < 50, times


@pytest.mark.parametrize("shape", SHAPES)
def test_ten_thousand_corners_within_half_a_second(shape):
    index, positions = as_face(SHAPES[shape](10000))
    messages = []
    seconds = best_time(lambda: tg.triangulate(index, positions, warn=messages.append), 3)
    assert seconds <= 0.5 and messages == []


def assert_tiles(p2, tris, rng, slack=0.0, samples=3000):
    """Triangles ``tris`` (indices into p2) tile polygon p2 (counter-clockwise, even-odd
    inside): each counter-clockwise (to ``slack`` times the polygon's area: a face turned
    in 3-D has straight runs of corners no longer exactly straight), areas summing to the
    polygon's, every sample point inside the polygon in exactly one triangle, outside it
    in none."""
    t = p2[np.asarray(tris)]
    a, b = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    doubled = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    x, y = p2[:, 0], p2[:, 1]
    shoelace = np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert (doubled > -slack * shoelace).all()
    assert doubled.sum() == pytest.approx(shoelace, rel=1e-9)
    q = rng.uniform(p2.min(axis=0), p2.max(axis=0), (samples, 2))
    cover = np.zeros(len(q), int)
    for corners in t:
        inside = np.ones(len(q), bool)
        for o, e in zip(corners, np.roll(corners, -1, axis=0) - corners):
            inside &= e[0] * (q[:, 1] - o[1]) - e[1] * (q[:, 0] - o[0]) > 0
        cover += inside
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    in_polygon = np.zeros(len(q), bool)
    for i in range(len(p2)):                                  # even-odd crossings
        spans = (y[i] > q[:, 1]) != (y2[i] > q[:, 1])
        dy = np.where(y2[i] != y[i], y2[i] - y[i], 1.0)
        in_polygon ^= spans & (q[:, 0] < x[i] + (q[:, 1] - y[i]) * (x2[i] - x[i]) / dy)
    assert (cover[~in_polygon] == 0).all()
    assert (cover[in_polygon] == 1).mean() > 0.999           # a sample on an edge is in none


@pytest.mark.parametrize("seed", range(4))
def test_triangles_tile_random_simple_polygons(seed):
    """Through triangulate (both clippers, by size), and ear_clip_indexed alone on small
    polygons too: random stars, spirals, combs, bridged holes, turned in 3-D."""
    rng = np.random.default_rng(seed)
    for k in range(16):
        n = int(rng.integers(5, 300))
        p2 = [random_star(n, rng), spiral(max(n, 8)), holed(max(n, 16)), comb(max(n, 6))][k % 4]
        index, positions = as_face(p2, rng)
        messages = []
        tris, faces, _ = tg.triangulate(index, positions, warn=messages.append)
        assert messages == [] and (faces == 0).all()
        assert_tiles(p2, index[tris], rng, slack=1e-9)
        assert_tiles(p2, tg.ear_clip_indexed(p2), rng)


def test_hundred_thousand_corners():
    index, positions = as_face(star(100000))
    tris, _, _ = tg.triangulate(index, positions)
    assert len(tris) == 99998


def test_self_crossing_polygon_of_many_corners_ends_within_its_budget():
    """10,000 random points as one face: the indexed clipper gives up within its work
    budget, and the face is a fan, reported; in a subprocess with a time limit."""
    code = ("import numpy as np; from clraster.scene import triangulate as tg\n"
            "p = np.random.default_rng(0).uniform(0, 1, (10000, 3)); p[:, 2] = 0\n"
            "m = []; t, f, _ = tg.triangulate(np.r_[np.arange(10000), -1], p, warn=m.append)\n"
            "print(len(t), m)\n")
    proc = run_limited(["-c", code], timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("9998 ['1 ") and "fan-triangulated" in proc.stdout
