"""Kernel sources and the per-context program cache."""
import re
from pathlib import Path

import numpy as np

from ..errors import KernelBuildError, LayoutMismatchError
from .. import layout
from .variants import defines, enum_defines

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$', re.M)


def kernel_dir():
    """The folder of the .cl sources: package data when installed, ../kernels in a checkout."""
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "kernels", here.parent / "kernels"):
        if (candidate / "common.h").is_file():
            return candidate
    raise KernelBuildError(f"kernel sources not found next to {here}; reinstall clraster")


def load_source(filename):
    """The text of ``kernels/filename`` with its #includes inlined (each file once), so that
    PoCL's kernel cache sees every byte the program depends on."""
    base = kernel_dir()
    seen = set()

    def expand(name):
        if name in seen:
            return ""
        seen.add(name)
        text = (base / name).read_text()
        return _INCLUDE.sub(lambda m: expand(m.group(1)), text)

    return expand(filename)


def _layout_check_body():
    stmts = []
    for name, dt in layout.STRUCTS.items():
        stmts.append(f"out[k++] = (uint)sizeof({name});")
        stmts += [f"out[k++] = OFF({name}, {f});" for f in dt.names]
    return " ".join(stmts)


def expected_layout():
    vals = []
    for dt in layout.STRUCTS.values():
        vals.append(dt.itemsize)
        vals += [dt.fields[f][1] for f in dt.names]
    return np.array(vals, dtype=np.uint32)


class Kernels:
    """A built program whose kernels are created once and reused (``kernels.name(...)``)."""

    def __init__(self, program):
        self.program = program
        self._kernels = {}

    def __getattr__(self, name):
        import pyopencl as cl
        if name.startswith("_"):
            raise AttributeError(name)
        k = self._kernels.get(name)
        if k is None:
            k = self._kernels[name] = cl.Kernel(self.program, name)
        return k


def _built(context, src, flags):
    """The program of ``src`` built with ``flags``, through pyopencl's binary cache (on disk,
    keyed by source, options, device and driver): PoCL's own cache still runs the C
    preprocessor over the OpenCL headers on every build (about 30 ms a program), while a
    program made from its cached binary builds in a few ms.  PYOPENCL_NO_CACHE=1, a cache
    that cannot be used, or a source that does not build, builds from source as pyopencl
    does (so that a build error carries the compiler's log)."""
    import os
    import warnings
    import pyopencl as cl
    from pyopencl.cache import create_built_program_from_source_cached
    if os.environ.get("PYOPENCL_NO_CACHE", "").lower() not in ("1", "true", "yes", "on"):
        try:
            with warnings.catch_warnings():      # pyopencl warns when its cache fails
                warnings.simplefilter("error")
                prog, _ = create_built_program_from_source_cached(
                    context, src, " ".join(flags).encode(), context.devices)
            return cl.Program(prog)
        except Exception:     # noqa: BLE001 - any trouble of the cache: build from source
            pass
    return cl.Program(context, src).build(options=flags)


class ProgramCache:
    """Builds each (kernel file, options) once per context."""

    def __init__(self, context):
        self.context = context
        self._programs = {}
        self.builds = 0          # programs compiled by this cache (tests check reuse)

    def get(self, filename, variant, used_options):
        opts = defines(variant, used_options)
        key = (filename, tuple(sorted(opts.items())))
        prog = self._programs.get(key)
        if prog is None:
            prog = Kernels(self._build(filename, opts))
            self._programs[key] = prog
        return prog

    def _build(self, filename, opts):
        import pyopencl as cl
        header = layout.c_header()
        header += "".join(f"#define {k} {v}\n" for k, v in enum_defines().items())
        header += "".join(f"#define {k} {v}\n" for k, v in opts.items())
        if filename == "layout.cl":
            header += f"#define LAYOUT_CHECK_BODY {_layout_check_body()}\n"
        src = header + load_source(filename)
        try:
            flags = ["-cl-std=CL1.2"] + (["-cl-fast-relaxed-math"] if opts.get("FAST_MATH") else [])
            prog = _built(self.context, src, flags)
        except cl.RuntimeError as exc:
            raise KernelBuildError(f"building kernels/{filename} failed:\n{exc}") from None
        self.builds += 1
        return prog

    def check_layout(self, queue):
        """Compare struct sizes and offsets on the device with the numpy dtypes."""
        import pyopencl as cl
        from .variants import Variant
        prog = self.get("layout.cl", Variant(), ())
        expect = expected_layout()
        got = np.zeros_like(expect)
        buf = cl.Buffer(self.context, cl.mem_flags.WRITE_ONLY, got.nbytes)
        prog.layout_check(queue, (1,), (1,), buf)
        cl.enqueue_copy(queue, got, buf)
        if not np.array_equal(got, expect):
            raise LayoutMismatchError(
                "struct layouts differ between clraster.layout and the device "
                f"compiler (expected {expect.tolist()}, device {got.tolist()}); "
                "report this with `clraster devices` output")
