"""Start-up: programs come from pyopencl's binary cache when it is there, and the image is
the same as a build from source."""
import os
import subprocess
import sys

from conftest import ROOT, SCENES, cli_env


def _render(out, **env):
    return subprocess.run([sys.executable, "-m", "clraster", "render",
                           str(SCENES / "course_sample.wrl"), "-o", str(out), "--size", "96x72"],
                          capture_output=True, text=True, env=dict(cli_env(), **env), cwd=ROOT)


def test_cached_binaries_and_source_builds_draw_the_same_bytes(tmp_path):
    cached, fresh = tmp_path / "cached.ppm", tmp_path / "fresh.ppm"
    for out, env in ((cached, {}), (cached, {}), (fresh, {"PYOPENCL_NO_CACHE": "1"})):
        r = _render(out, **env)
        assert r.returncode == 0 and r.stderr == "", r.stderr
    assert cached.read_bytes() == fresh.read_bytes()


def test_an_unusable_binary_cache_falls_back_to_source_builds(tmp_path):
    """A cache folder that cannot be written: same image, no warning lines."""
    home = tmp_path / "home"
    (home / ".cache").mkdir(parents=True)
    (home / ".cache" / "pyopencl").write_text("not a folder")
    out = tmp_path / "x.ppm"
    r = _render(out, HOME=str(home), XDG_CACHE_HOME=str(home / ".cache"))
    assert r.returncode == 0 and r.stderr == "", r.stderr
    ref = tmp_path / "ref.ppm"
    assert _render(ref, PYOPENCL_NO_CACHE="1").returncode == 0
    assert out.read_bytes() == ref.read_bytes()
    assert os.path.isfile(home / ".cache" / "pyopencl")
