"""Output files are written whole or not at all: killed writers leave nothing behind, several
outputs of one frame are replaced together, errors name the user's path, and new files get
the mode open() would give under the process's umask."""
import os
import signal
import subprocess
import sys
import textwrap

import pytest

import clraster
from clraster.images import fileio
from clraster.images.output import write_files
from conftest import SCENES, cli, cli_env, run_limited

linux_tmpfile = pytest.mark.skipif(not fileio._HAS_TMPFILE,
                                   reason="O_TMPFILE and /proc/self/fd are Linux only")

#: a writer that stops in the middle of its data and says so: the test then signals it
STALLED_WRITER = textwrap.dedent("""
    import os, sys, threading, time
    from clraster.images import fileio
    if sys.argv[2] == "named":
        fileio._HAS_TMPFILE = False          # the fallback: a hidden temporary beside it
    real_write = fileio._write_fd

    def stalled_write(fd, data):
        real_write(fd, data[:len(data) // 2])
        print("writing", flush=True)
        time.sleep(60)                       # the signal comes here, mid-write

    fileio._write_fd = stalled_write
    data = b"P5 1000 1000 255 " + bytes(4 << 20)
    if sys.argv[3] == "thread":              # a writer thread, as a turntable's
        with fileio.cleanup_on_sigterm():
            t = threading.Thread(target=fileio.atomic_write, args=(sys.argv[1], data))
            t.start()
            t.join()
    else:
        fileio.atomic_write(sys.argv[1], data)
""")


def _signal_mid_write(tmp_path, signum, mode, where="main"):
    target = tmp_path / "out" / "image.pgm"
    target.parent.mkdir()
    target.write_bytes(b"old")
    proc = subprocess.Popen([sys.executable, "-c", STALLED_WRITER, str(target), mode, where],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=cli_env())
    try:
        assert proc.stdout.readline() == b"writing\n", proc.stderr.read()[-2000:]
        proc.send_signal(signum)
        assert proc.wait(timeout=10) == -signum, proc.stderr.read()[-2000:]
    finally:
        proc.kill()
        proc.wait()
    return sorted(os.listdir(target.parent)), target.read_bytes()


@linux_tmpfile
def test_sigkill_mid_write_leaves_no_file(tmp_path):
    names, content = _signal_mid_write(tmp_path, signal.SIGKILL, "unnamed")
    assert names == ["image.pgm"] and content == b"old"


@linux_tmpfile
def test_sigterm_mid_write_leaves_no_file(tmp_path):
    names, content = _signal_mid_write(tmp_path, signal.SIGTERM, "unnamed")
    assert names == ["image.pgm"] and content == b"old"


@pytest.mark.parametrize("where", ["main", "thread"])
def test_sigterm_removes_the_named_temporary(tmp_path, where):
    names, content = _signal_mid_write(tmp_path, signal.SIGTERM, "named", where)
    assert names == ["image.pgm"] and content == b"old"


def test_sigterm_handler_is_only_installed_while_writing(tmp_path):
    before = signal.getsignal(signal.SIGTERM)
    fileio.atomic_write(tmp_path / "a.ppm", b"x")
    assert signal.getsignal(signal.SIGTERM) is before
    with fileio.cleanup_on_sigterm():
        assert signal.getsignal(signal.SIGTERM) is fileio._on_sigterm
        with fileio.cleanup_on_sigterm():
            fileio.atomic_write(tmp_path / "b.ppm", b"x")
        assert signal.getsignal(signal.SIGTERM) is fileio._on_sigterm
    assert signal.getsignal(signal.SIGTERM) is before


@pytest.mark.parametrize("unnamed", [True, False], ids=["o_tmpfile", "named_temp"])
def test_replaces_whole_and_leaves_nothing_else(tmp_path, monkeypatch, unnamed):
    if unnamed and not fileio._HAS_TMPFILE:
        pytest.skip("O_TMPFILE is Linux only")
    monkeypatch.setattr(fileio, "_HAS_TMPFILE", unnamed)
    path = tmp_path / "img.ppm"
    fileio.atomic_write(path, b"first")          # a new name
    fileio.atomic_write(path, b"second")         # over an existing file
    assert path.read_bytes() == b"second" and os.listdir(tmp_path) == ["img.ppm"]


@pytest.mark.parametrize("unnamed", [True, False], ids=["o_tmpfile", "named_temp"])
def test_several_outputs_all_or_nothing(tmp_path, monkeypatch, unnamed):
    if unnamed and not fileio._HAS_TMPFILE:
        pytest.skip("O_TMPFILE is Linux only")
    monkeypatch.setattr(fileio, "_HAS_TMPFILE", unnamed)
    color, depth = tmp_path / "c.png", tmp_path / "d.pgm"
    color.write_bytes(b"old colour")
    depth.mkdir()                                # the second output cannot be written
    with pytest.raises(IsADirectoryError) as info:
        write_files({color: b"new colour", depth: b"new depth"})
    assert str(depth) in str(info.value) and ".clraster-" not in str(info.value)
    assert color.read_bytes() == b"old colour"
    assert sorted(os.listdir(tmp_path)) == ["c.png", "d.pgm"]
    # the second one's folder is a file: nothing written either
    (tmp_path / "file").write_bytes(b"")
    with pytest.raises(NotADirectoryError, match="cannot make its folder") as info:
        write_files({color: b"new colour", tmp_path / "file" / "i.npy": b"ids"})
    assert info.value.filename == str(tmp_path / "file" / "i.npy")
    assert color.read_bytes() == b"old colour"


def test_one_file_named_for_two_outputs_is_refused(tmp_path):
    from clraster.images.output import check_names
    with pytest.raises(clraster.ImageFormatError, match="two outputs"):
        check_names(tmp_path / "c.png", tmp_path / "x.npy", tmp_path / "x.npy")
    with pytest.raises(clraster.ImageFormatError, match="two outputs"):
        check_names(tmp_path / "c.npy", None, tmp_path / ".." / tmp_path.name / "c.npy")


def test_errors_name_the_users_path(tmp_path):
    (tmp_path / "dir.png").mkdir()
    with pytest.raises(IsADirectoryError) as info:
        fileio.atomic_write(tmp_path / "dir.png", b"x")
    assert info.value.filename == str(tmp_path / "dir.png")
    assert "cannot write (Is a directory)" in str(info.value)
    with pytest.raises(FileNotFoundError) as info:
        fileio.atomic_write(tmp_path / "missing" / "a.png", b"x")
    assert info.value.filename == str(tmp_path / "missing" / "a.png")
    with pytest.raises(clraster.ImageFormatError, match="NUL"):
        fileio.atomic_write(str(tmp_path / "a\0.png"), b"x")
    assert sorted(os.listdir(tmp_path)) == ["dir.png"]


def test_cli_output_errors_are_one_line_with_the_users_path(tmp_path):
    color = tmp_path / "c.ppm"
    color.write_bytes(b"keep")
    (tmp_path / "d.pgm").mkdir()
    r = cli("render", SCENES / "course_sample.wrl", "-o", color, "--depth-out",
            tmp_path / "d.pgm", "--size", "16x12")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert lines[0] == f"clraster: {tmp_path / 'd.pgm'}: cannot write (Is a directory)"
    assert color.read_bytes() == b"keep"
    assert sorted(os.listdir(tmp_path)) == ["c.ppm", "d.pgm"]


MODE_PROBE = textwrap.dedent("""
    import os, sys
    from clraster.images import fileio
    unnamed = fileio._HAS_TMPFILE
    for n, (umask, kind) in enumerate(arg.split(":") for arg in sys.argv[2:]):
        os.umask(int(umask, 8))
        fileio._HAS_TMPFILE = unnamed and kind == "unnamed"
        ours, plain = (os.path.join(sys.argv[1], f"{name}{n}") for name in ("new", "plain"))
        fileio.atomic_write(ours, b"x")
        with open(plain, "wb"):
            pass
        print(oct(os.stat(ours).st_mode & 0o777), oct(os.stat(plain).st_mode & 0o777))
""")


def test_file_mode_follows_the_umask(tmp_path):
    cases = [("027", "0o640"), ("002", "0o664"), ("077", "0o600"), ("000", "0o666")]
    args = [f"{umask}:{kind}" for kind in ("unnamed", "named") for umask, _ in cases]
    r = run_limited(["-c", MODE_PROBE, tmp_path, *args], timeout=20)
    assert r.returncode == 0, r.stderr
    modes = [line.split() for line in r.stdout.splitlines()]
    assert modes == [[mode, mode] for _ in ("unnamed", "named") for _, mode in cases]


def test_import_does_not_touch_the_umask():
    code = ("import os\n"
            "def refuse(*a):\n"
            "    raise SystemExit('os.umask called')\n"
            "os.umask = refuse\n"
            "import clraster, clraster.images.fileio, clraster.images.output\n")
    r = run_limited(["-c", code], timeout=30)
    assert r.returncode == 0, r.stderr
