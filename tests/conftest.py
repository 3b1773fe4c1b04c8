"""Test fixtures: one Renderer per available OpenCL device (parametrized), helpers.

Device quirks known to matter are listed here with the version they apply to: none so far
(PoCL 3.0 / 3.1 CPU pass everything)."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import clraster

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"
#: the real-world VRML 1.0 worlds (castle-engine demo-models, GPL): $CLRASTER_VRML1, else
#: ../shared/vrml1 beside the checkout; tests that read them skip when the folder is absent
SHARED_VRML = Path(os.environ.get("CLRASTER_VRML1") or ROOT.parent / "shared" / "vrml1")
FAILED_DIR = ROOT / "out" / "failed"


def cli_env():
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def cli(*args, cwd=ROOT):
    """Run ``python -m clraster ARGS`` with pipes for its output (not a terminal)."""
    return subprocess.run([sys.executable, "-m", "clraster", *map(str, args)],
                          capture_output=True, text=True, env=cli_env(), cwd=cwd)


def _device_specs():
    try:
        return [d.index for d in clraster.devices()]
    except clraster.DeviceError:
        return []


DEVICES = _device_specs()


@pytest.fixture(scope="session", params=DEVICES or [None], ids=lambda s: f"dev{s}")
def renderer(request):
    if request.param is None:
        pytest.fail("no OpenCL device: install with pip install '.[pocl]'")
    return clraster.Renderer(request.param)


def save_failure(name, *images):
    """Write images of a failing comparison to out/failed/ for inspection."""
    FAILED_DIR.mkdir(parents=True, exist_ok=True)
    img = np.concatenate([np.asarray(i, np.uint8) for i in images], axis=1)
    clraster.write_ppm(str(FAILED_DIR / f"{name}.ppm"), img)


def compare_to_reference(name, frame, ref, interior_tol=4, bad_level=8, max_bad_frac=1e-3,
                         max_cov_frac=3e-3):
    """The acceptance rule against the reference: interior pixels (both hit the same
    triangle, and the pixel and its 4 neighbours do so, away from silhouettes and colour edges) within
    ``interior_tol`` levels, at most ``max_bad_frac`` of them more than ``bad_level`` off,
    coverage (hit / miss) differing on at most ``max_cov_frac`` of the pixels."""
    ids, rids = frame.triangle_id, ref.triangle_id
    cov_diff = ((ids >= 0) != (rids >= 0)).mean()
    same = (ids == rids) & (ids >= 0)
    interior = same.copy()
    interior[1:, :] &= same[:-1, :]
    interior[:-1, :] &= same[1:, :]
    interior[:, 1:] &= same[:, :-1]
    interior[:, :-1] &= same[:, 1:]
    err = np.abs(frame.color.astype(int) - ref.color.astype(int)).max(axis=2)
    worst = int(err[interior].max()) if interior.any() else 0
    bad = float((err[interior] > bad_level).mean()) if interior.any() else 0.0
    ok = cov_diff <= max_cov_frac and bad <= max_bad_frac and (
        np.percentile(err[interior], 99.9) <= interior_tol if interior.any() else True)
    if not ok:
        save_failure(name, frame.color, ref.color, np.repeat(np.minimum(err * 16, 255)
                                                             .astype(np.uint8)[..., None], 3, 2))
    assert cov_diff <= max_cov_frac, f"{name}: coverage differs on {cov_diff:.4%} of pixels"
    assert bad <= max_bad_frac, f"{name}: {bad:.4%} of interior pixels > {bad_level} off"
    if interior.any():
        assert np.percentile(err[interior], 99.9) <= interior_tol, \
            f"{name}: interior error {worst} (99.9th pct {np.percentile(err[interior], 99.9)})"
    return {"cov_diff": cov_diff, "worst": worst, "bad_frac": bad, "n_interior": int(interior.sum())}


def run_limited(args, timeout=10.0, memory_bytes=2 << 30, cwd=ROOT, input=None):
    """Run ``python ARGS`` (e.g. ``["-m", "clraster", "render", ...]`` or ``["-c", code]``)
    under a wall-clock limit and an address-space cap (``resource.setrlimit``), for input
    that might hang or eat memory.  A run past ``timeout`` fails the test; the result is
    the CompletedProcess (text output)."""
    import resource

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
    try:
        return subprocess.run([sys.executable, *map(str, args)], capture_output=True,
                              text=True, env=cli_env(), cwd=cwd, timeout=timeout,
                              preexec_fn=cap, input=input, stdin=None if input is not None
                              else subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        pytest.fail(f"python {' '.join(map(str, args))[:200]} ran past {timeout} s")


def load_both_ways(path, text):
    """Yield after loading ``text`` from the file ``path`` (written here) and then from the
    string, a ParseError passed over: for checks of what a load, good or failed, leaves."""
    from clraster.errors import ParseError
    from clraster.scene import vrml
    path.write_text(text)
    for load, arg in ((vrml.load, path), (vrml.loads, text)):
        try:
            load(arg)
        except ParseError:
            pass
        yield


def assert_one_line_error(proc):
    """The CLI's promise for a bad input: exit status 2 and one line on stderr, no
    traceback."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("clraster: "), proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
