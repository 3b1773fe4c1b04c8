"""Mutation fuzzer for the VRML 1.0 loader: every case must end in a project error or a scene.

    python benchmarks/fuzz.py --cases 10000 [--seed S] [--corpus DIR ...] [--jobs N]
        [--timeout 10] [--memory-gb 2] [--save-failures DIR] [--render] [--markdown FILE]

Each case takes a world of the corpus (default: the real worlds in ../shared/vrml1 next to
the repository, or $CLRASTER_VRML1, plus the repository's scenes/*.wrl), applies 1-4
operators of ``benchmarks/vrml_fuzzing.py`` (bytes, tokens, hostile snippets, DEF/USE
doubling; sometimes a gzip layer, valid or corrupt), writes it into a mirror of the world's
folder (real folders, symlinks to the original files, so relative inline and texture names
still resolve; the corpus itself is never written) and runs ``clraster.load`` on it (and a
64x48 render with --render) in a child forked from this process after clraster and numpy
are imported, so a case costs milliseconds.  The child runs under
``RLIMIT_AS = --memory-gb`` and is killed past ``--timeout`` seconds.  Its loads run under a
triangle budget that fits those caps (``--max-triangles``, default TRIANGLES_PER_GB per GB
of the memory cap): a world that expands past the budget must end in a BudgetError at
once; one below it is built, and must be built within the caps.

Outcomes: ok (a sound Scene), project-error (a ``clraster.ClrasterError``, counted by
type), bad-scene (a Scene with numbers beyond float32 or indices out of range:
``vrml_fuzzing.scene_problems``), foreign-exception (any other exception: type, where it was
raised, the input saved), timeout, memory (MemoryError, or killed by SIGKILL without this
fuzzer asking: the kernel's OOM killer), crash (any other signal, or a child that died
without a word).  Exit status 1 when any case was a foreign exception, bad scene, timeout,
memory or crash.  Also reported, without failing the run: messages with control characters
or over a length (``vrml_fuzzing.message_problems``), Python warnings and raw output that
bypassed the loader's warnings, the slowest cases, the largest peak memory.

Case ``i`` draws everything from ``random.Random(f"{seed}:{i}")``, so a run is the same for
any --jobs, and one case replays with ``--first i --cases 1``."""
import argparse
import json
import os
import re
import select
import shutil
import signal
import sys
import tempfile
import time
import traceback
from pathlib import Path

# one thread per child: the fuzzer forks children, and BLAS thread pools make that costly
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import gzip  # noqa: E402
import random  # noqa: E402
import resource  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import clraster  # noqa: E402
from clraster.errors import printable  # noqa: E402

import vrml_fuzzing  # noqa: E402  (beside this script)

OUTCOMES = ("ok", "project-error", "bad-scene", "foreign-exception", "timeout", "memory",
            "crash")
FAILURES = ("bad-scene", "foreign-exception", "timeout", "memory", "crash")
WORLD_SUFFIXES = (".wrl", ".wrl.gz", ".wrz")
#: share of cases whose result is wrapped in a gzip layer (valid or corrupt)
GZIP_SHARE = 0.15
#: bytes of a child's stray stdout/stderr kept for the report
STRAY_OUTPUT_BYTES = 2000


def default_corpus():
    shared = os.environ.get("CLRASTER_VRML1") or str(ROOT.parent / "shared" / "vrml1")
    return [Path(shared), ROOT / "scenes"]


def find_worlds(folders):
    """(corpus folder, world file) pairs, sorted, for every VRML file in ``folders``."""
    worlds = []
    for folder in folders:
        folder = Path(folder).resolve()
        if not folder.is_dir():
            print(f"fuzz: corpus folder {folder} missing, skipped", file=sys.stderr)
            continue
        worlds += [(folder, p) for p in sorted(folder.rglob("*"))
                   if p.is_file() and p.name.endswith(WORLD_SUFFIXES)]
    return worlds


def make_workspace(worlds, parent=None):
    """A temp folder with one mirror per corpus folder (real folders, each file a symlink to
    the original) and special files for hostile snippets; returns (path, mirrors by corpus
    folder, Context)."""
    space = Path(tempfile.mkdtemp(prefix="clraster-fuzz-", dir=parent))
    mirrors = {}
    for k, corpus in enumerate(sorted({c for c, _ in worlds})):
        mirror = space / f"corpus{k}"
        for src in sorted(corpus.rglob("*")):
            dst = mirror / src.relative_to(corpus)
            if src.is_dir():
                dst.mkdir(parents=True, exist_ok=True)
            else:
                dst.parent.mkdir(parents=True, exist_ok=True)
                dst.symlink_to(src)
        mirrors[corpus] = mirror
    special = space / "special"
    (special / "folder").mkdir(parents=True)
    os.mkfifo(special / "fifo")
    (special / "loop_a").symlink_to(special / "loop_b")
    (special / "loop_b").symlink_to(special / "loop_a")
    bomb = gzip.compress(b"#VRML V1.0 ascii\n", mtime=0)
    bomb += gzip.compress(b" " * (1 << 20), mtime=0) * 1024       # 1 GiB of spaces
    (special / "bomb.wrl.gz").write_bytes(bomb)
    context = dict(fifo=str(special / "fifo"), symlink_loop=str(special / "loop_a"),
                   directory=str(special / "folder"), gzip_bomb=str(special / "bomb.wrl.gz"))
    return space, mirrors, context


def read_world(path):
    data = path.read_bytes()
    return gzip.decompress(data) if data[:2] == b"\x1f\x8b" else data


def make_case(index, seed, worlds, mirrors, context):
    """The input of case ``index``: (path written, corpus-relative source, descriptions)."""
    rng = random.Random(f"{seed}:{index}")
    corpus, world = worlds[rng.randrange(len(worlds))]
    folder = mirrors[corpus] / world.parent.relative_to(corpus)
    wrap = rng.random() < GZIP_SHARE
    name = f"fuzz-case-{index}.wrl" + (".gz" if wrap else "")
    ctx = vrml_fuzzing.Context(own_name=name, **context)
    data, ops = vrml_fuzzing.mutate(read_world(world), rng, rng.randrange(1, 5),
                                    vrml_fuzzing.ALL, ctx)
    if wrap:
        data, what = vrml_fuzzing.gzip_wrap(data, rng, ctx)
        ops.append(what)
    path = folder / name
    path.write_bytes(data)
    return path, str(world.relative_to(corpus)), ops


def type_name(exc):
    """``zlib.error``, ``numpy.linalg.LinAlgError``; builtins by their bare name."""
    kind = type(exc)
    module = kind.__module__
    if module == "builtins":
        return kind.__qualname__
    public = module.split("._")[0] if "._" in module else module
    return f"{public}.{kind.__qualname__}"


def where_raised(exc):
    """``file:line in function`` of the innermost frame inside this repository, then of the
    innermost frame of all when that one lies outside (numpy, the standard library)."""
    def show(f, inside):
        name = str(Path(f.filename).resolve().relative_to(ROOT)) if inside else \
            Path(f.filename).name
        return f"{name}:{f.lineno} in {f.name}"

    def inside(f):
        return Path(f.filename).resolve().is_relative_to(ROOT / "clraster")
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    ours = [f for f in frames if inside(f)]
    parts = [show(ours[-1], True)] if ours else []
    if not inside(frames[-1]):
        parts.append(show(frames[-1], False))
    return " -> ".join(parts)


#: triangles the loads may expand to per GB of --memory-gb: a load peaks at 350-550 bytes a
#: triangle, and the slowest build paths (many small textured shapes) take about 5 us a
#: triangle, so 1M per GB keeps a case under both a 2 GB cap and a 10 s limit
TRIANGLES_PER_GB = 1_000_000


def run_case(path, render, max_triangles=None):
    """In the child: load (and render) ``path`` under the triangle budget; the result as a
    dict."""
    result = {"python_warnings": []}
    messages = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        try:
            scene = clraster.load(path, max_triangles=max_triangles)
            result["load_s"] = time.perf_counter() - t0
            problems = vrml_fuzzing.scene_problems(scene)
            result.update(triangles=int(scene.n_triangles), warnings=len(scene.warnings))
            messages = [str(w) for w in scene.warnings]
            if problems:                  # typed by the field, e.g. lights.location
                kind = re.sub(r"\[\d+\]", "", problems[0].split(" ")[0])
                result.update(outcome="bad-scene", type=kind, message="; ".join(problems)[:300])
            elif render:
                clraster.Renderer().render(scene, width=64, height=48)
                result["outcome"] = "ok"
            else:
                result["outcome"] = "ok"
        except MemoryError as exc:
            result.update(outcome="memory", type="MemoryError", frame=where_raised(exc),
                          message=printable(exc, 200))
        except clraster.ClrasterError as exc:
            result.update(outcome="project-error", type=type(exc).__name__,
                          message=printable(exc, 200))
            messages = [str(exc)]
        except Exception as exc:                            # noqa: BLE001: what we hunt
            result.update(outcome="foreign-exception", type=type_name(exc),
                          frame=where_raised(exc), message=printable(exc, 200))
        result.setdefault("load_s", time.perf_counter() - t0)
    bad = [p for m in messages for p in vrml_fuzzing.message_problems(m)]
    if bad:
        result["unsafe_message"] = printable(bad[0], 160)
    result["python_warnings"] = sorted({f"{w.category.__name__}: {printable(w.message, 80)}"
                                        for w in caught})[:3]
    return result


def child_main(index, args, worlds, mirrors, context, pipe_w, stray_path):
    """The forked child of one case: cap memory, make the case, report it, run it."""
    code = 0
    try:
        cap = int(args.memory_gb * (1 << 30))
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
        out = os.open(stray_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        os.dup2(out, 1)
        os.dup2(out, 2)
        path, source, ops = make_case(index, args.seed, worlds, mirrors, context)
        os.write(pipe_w, (json.dumps({"file": str(path), "source": source, "ops": ops})
                          + "\n").encode())
        result = run_case(path, args.render, args.max_triangles)
        os.write(pipe_w, (json.dumps(result) + "\n").encode())
    except MemoryError:
        try:
            os.write(pipe_w, b'{"outcome": "memory", "type": "MemoryError"}\n')
        except OSError:
            code = 3
    except BaseException:                                   # noqa: BLE001: report, then die
        try:
            os.write(pipe_w, (json.dumps({"outcome": "crash", "type": "fuzzer",
                                          "message": printable(traceback.format_exc(), 300)})
                              + "\n").encode())
        except OSError:
            code = 3
    finally:
        os._exit(code)


class Running:
    """One child in flight."""

    def __init__(self, index, pid, fd, stray_path, timeout):
        self.index, self.pid, self.fd, self.stray_path = index, pid, fd, stray_path
        self.started = time.perf_counter()
        self.deadline = self.started + timeout
        self.buffer = b""
        self.killed = False


def finish(run, space):
    """Reap a child whose pipe closed; its record (``space``, the temp folder, shortened to
    <cases> in messages)."""
    _, status, usage = os.wait4(run.pid, 0)
    wall_s = time.perf_counter() - run.started
    lines = [json.loads(line) for line in run.buffer.decode(errors="replace").splitlines()
             if line.strip().startswith("{")]
    record = {"case": run.index, "wall_s": round(wall_s, 4),
              "peak_mb": round(usage.ru_maxrss / 1024, 1)}      # ru_maxrss is in KiB
    if lines and "file" in lines[0]:
        record.update(lines.pop(0))
    result = lines[0] if lines else {}
    if run.killed:
        result = dict(result, outcome="timeout", type="timeout")
    elif os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        name = signal.Signals(sig).name
        result = dict(result, outcome="memory" if sig == signal.SIGKILL else "crash",
                      type=name, message=f"killed by {name}")
    elif not result:
        result = {"outcome": "crash", "type": "no-result",
                  "message": f"exit status {os.WEXITSTATUS(status)} without a result"}
    for key in ("message", "unsafe_message"):
        if key in result:
            result[key] = result[key].replace(str(space), "<cases>")
    record.update(result)
    try:
        stray = Path(run.stray_path).read_bytes()[:STRAY_OUTPUT_BYTES]
        os.unlink(run.stray_path)
    except OSError:
        stray = b""
    if stray.strip():
        record["stray_output"] = printable(stray.decode(errors="replace"), 200)
    return record


def run_all(args, worlds, mirrors, context, space):
    """Every case, --jobs at a time; the records in case order."""
    records, running = [], {}
    todo = iter(range(args.first, args.first + args.cases))
    pending = True
    progress_every = max(1, args.cases // 20)
    while pending or running:
        while pending and len(running) < args.jobs:
            index = next(todo, None)
            if index is None:
                pending = False
                break
            stray_path = str(space / f"stray-{index}.txt")
            pipe_r, pipe_w = os.pipe()
            pid = os.fork()
            if pid == 0:
                os.close(pipe_r)
                child_main(index, args, worlds, mirrors, context, pipe_w, stray_path)
            os.close(pipe_w)
            running[pipe_r] = Running(index, pid, pipe_r, stray_path, args.timeout)
        if not running:
            break
        now = time.perf_counter()
        wait_s = max(0.0, min(r.deadline for r in running.values()) - now)
        ready, _, _ = select.select(list(running), [], [], wait_s)
        for fd in ready:
            run = running[fd]
            chunk = os.read(fd, 1 << 16)
            if chunk:
                run.buffer += chunk
                continue
            os.close(fd)
            del running[fd]
            record = finish(run, space)
            keep_or_drop(record, args.save_failures)
            records.append(record)
            if len(records) % progress_every == 0:
                print(f"fuzz: {len(records)}/{args.cases} cases", file=sys.stderr, flush=True)
        now = time.perf_counter()
        for run in running.values():
            if not run.killed and now > run.deadline:
                os.kill(run.pid, signal.SIGKILL)
                run.killed = True
    return sorted(records, key=lambda r: r["case"])


def keep_or_drop(record, folder):
    """Copy a failing case's input into ``folder`` (when given), then delete the case file."""
    src = Path(record.get("file", ""))
    if not record.get("file") or not src.exists():
        return
    if folder and record["outcome"] in FAILURES:
        dst = Path(folder) / f"case-{record['case']}-{record['outcome']}{''.join(src.suffixes)}"
        shutil.copyfile(src, dst)
        record["saved"] = dst.name
    src.unlink()


def write_failure_index(records, folder):
    """index.json in ``folder``: the record of every failing case (saved input, the world it
    was made from, operators, outcome, type, where raised, seconds, peak memory).  A saved
    input names inlines and textures relative to its world: copy it next to that world (or
    replay it with --first CASE --cases 1) to reproduce it."""
    index = [{k: v for k, v in r.items() if k != "file"} for r in records
             if r["outcome"] in FAILURES]
    (Path(folder) / "index.json").write_text(json.dumps(index, indent=1) + "\n")
    return len(index)


def _table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |" for row in rows]
    return "\n".join(out)


def _example(r):
    return f"case {r['case']} ({r.get('source', '?')}: {'; '.join(r.get('ops', []))[:160]})"


def summary(records, args, seconds, corpus):
    """The report as markdown."""
    n = len(records)
    by = {o: [r for r in records if r["outcome"] == o] for o in OUTCOMES}
    over_time = [r for r in records if r["outcome"] == "timeout" or r["wall_s"] > args.timeout]
    over_memory = [r for r in records if r["outcome"] == "memory"
                   or r["peak_mb"] > args.memory_gb * 1024]
    lines = [f"clraster fuzz: {n} cases (first {args.first}), seed {args.seed}, "
             f"{len({r.get('source') for r in records})} worlds of {', '.join(map(str, corpus))}; "
             f"{seconds:.1f} s with --jobs {args.jobs}, timeout {args.timeout:g} s, memory cap "
             f"{args.memory_gb:g} GB, triangle budget {args.max_triangles:,}"
             f"{', render' if args.render else ''}", "",
             _table(["outcome", "cases", "share"],
                    [(o, len(by[o]), f"{100 * len(by[o]) / max(1, n):.1f} %") for o in OUTCOMES])]
    groups = {}
    for r in by["project-error"]:
        groups.setdefault(r["type"], []).append(r)
    if groups:
        lines += ["", "Project errors by type:", "",
                  _table(["type", "cases", "example message"],
                         [(t, len(rs), rs[0].get("message", "")[:120])
                          for t, rs in sorted(groups.items(), key=lambda kv: -len(kv[1]))])]
    failures = {}
    for r in records:
        if r["outcome"] in FAILURES:
            key = (r["outcome"], r.get("type", ""), r.get("frame", ""))
            failures.setdefault(key, []).append(r)
    if failures:
        lines += ["", "Failures by class (outcome, type, where: the innermost frame in clraster/, "
                  "then the innermost of all when outside):", "",
                  _table(["outcome", "type", "where", "cases", "message", "example"],
                         [(o, t, f, len(rs), rs[0].get("message", "")[:100], _example(rs[0]))
                          for (o, t, f), rs in sorted(failures.items(),
                                                      key=lambda kv: -len(kv[1]))])]
    slow = sorted(records, key=lambda r: -r["wall_s"])[:5]
    lines += ["", "Slowest cases:", "",
              _table(["case", "wall s", "load s", "outcome", "world", "operators"],
                     [(r["case"], f"{r['wall_s']:.2f}",
                       f"{r['load_s']:.2f}" if "load_s" in r else "-",
                       r["outcome"], r.get("source", "?"), "; ".join(r.get("ops", []))[:120])
                      for r in slow])]
    big = sorted(records, key=lambda r: -r["peak_mb"])[:5]
    lines += ["", "Largest peak memory (child's peak RSS, this process's pages included):", "",
              _table(["case", "peak MB", "outcome", "world", "operators"],
                     [(r["case"], f"{r['peak_mb']:.0f}", r["outcome"], r.get("source", "?"),
                       "; ".join(r.get("ops", []))[:120]) for r in big])]
    noisy = [r for r in records if r.get("python_warnings") or r.get("stray_output")]
    if noisy:
        kinds = {}
        for r in noisy:
            for w in r.get("python_warnings", []) or ["stray output: " + r["stray_output"]]:
                kinds.setdefault(w.split(":")[0], []).append((r, w))
        lines += ["", "Output that bypassed the loader's warnings (Python warnings, raw "
                  "stdout/stderr):", "",
                  _table(["kind", "cases", "example"],
                         [(k, len(v), f"{v[0][1][:100]} -- case {v[0][0]['case']}")
                          for k, v in sorted(kinds.items())])]
    unsafe = [r for r in records if r.get("unsafe_message")]
    if unsafe:
        kinds = {}
        for r in unsafe:
            kind = ("control characters" if r["unsafe_message"].startswith("control")
                    else "too long")
            kinds.setdefault(kind, []).append(r)
        lines += ["", "Messages (errors, warnings) with control characters or over "
                  f"{vrml_fuzzing.MESSAGE_CHARS} characters:", "",
                  _table(["problem", "cases", "example"],
                         [(k, len(v), f"{v[0]['unsafe_message'][:100]} -- case {v[0]['case']}")
                          for k, v in sorted(kinds.items())])]
    foreign = len(by["foreign-exception"]) + len(by["bad-scene"]) + len(by["crash"])
    lines += ["", f"Verdict: {len(by['foreign-exception'])} non-project exceptions, "
              f"{len(by['bad-scene'])} bad scenes, {len(by['crash'])} crashes, "
              f"{len(over_time)} runs over {args.timeout:g} s, {len(over_memory)} runs over "
              f"{args.memory_gb:g} GB: {'FAIL' if foreign or over_time or over_memory else 'PASS'}"]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--first", type=int, default=0, help="index of the first case (replay)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--corpus", action="append", default=None, metavar="DIR",
                    help="folder of worlds (repeatable; default: $CLRASTER_VRML1 or "
                         "../shared/vrml1, and scenes/)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds per case")
    ap.add_argument("--memory-gb", type=float, default=2.0, help="address-space cap per case")
    ap.add_argument("--max-triangles", type=int, default=None, metavar="N",
                    help="the loads' triangle budget (default: TRIANGLES_PER_GB per GB of "
                         "--memory-gb, the budget that fits the per-case caps)")
    ap.add_argument("--save-failures", default=None, metavar="DIR")
    ap.add_argument("--render", action="store_true", help="also render each loaded scene")
    ap.add_argument("--markdown", default=None, metavar="FILE", help="write the summary here")
    ap.add_argument("--keep", action="store_true", help="keep the temp folder of cases")
    args = ap.parse_args(argv)
    if args.cases < 1 or args.jobs < 1 or args.timeout <= 0 or args.memory_gb <= 0:
        ap.error("--cases, --jobs, --timeout and --memory-gb must be positive")
    if args.max_triangles is None:
        args.max_triangles = max(1, int(args.memory_gb * TRIANGLES_PER_GB))
    if args.max_triangles < 1:
        ap.error("--max-triangles must be positive")
    corpus = [Path(c) for c in (args.corpus or default_corpus())]
    worlds = find_worlds(corpus)
    if not worlds:
        ap.error(f"no VRML worlds in {', '.join(map(str, corpus))}")
    if args.save_failures:
        Path(args.save_failures).mkdir(parents=True, exist_ok=True)
    space, mirrors, context = make_workspace(worlds)
    t0 = time.perf_counter()
    try:
        records = run_all(args, worlds, mirrors, context, space)
        seconds = time.perf_counter() - t0
        if args.save_failures:
            saved = write_failure_index(records, args.save_failures)
            print(f"fuzz: {saved} failing inputs in {args.save_failures}", file=sys.stderr)
    finally:
        if args.keep:
            print(f"fuzz: cases kept in {space}", file=sys.stderr)
        else:
            shutil.rmtree(space, ignore_errors=True)
    report = summary(records, args, seconds, corpus)
    print(report)
    if args.markdown:
        Path(args.markdown).write_text(report)
    failed = any(r["outcome"] in FAILURES or r["wall_s"] > args.timeout for r in records)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
