"""Running jobs: in this process, in a ``concurrent.futures`` executor or on Dask workers.

Every process keeps one :class:`Renderer` per device and the last few scenes it loaded, so
the OpenCL context, the compiled kernels and the scene's device buffers are made once per
worker process, not once per job.  Threads of one process (a thread pool, a Dask worker
with several threads) share them: rendering takes the process's lock (PoCL already spreads
one frame over every core), while encoding and writing the files run outside it.  Results come back in job order; a job
that fails becomes a failed :class:`JobResult` and the others go on."""
import hashlib
import os
import pickle
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import RenderOptionError
from .jobs import Job

#: scenes each worker keeps loaded (with their device buffers), least recently used out
SCENES_PER_WORKER = 4

#: the per-process cache: renderers by device, scenes by content; _LOCK guards it and the
#: renderers' OpenCL queues
_STATE = {"renderers": {}, "scenes": OrderedDict()}
_LOCK = threading.RLock()


@dataclass
class JobResult:
    """index: the job's position; ok / error: how it went; seconds: time in the worker
    (load, render, encode, write); files: paths written; color, depth, triangle_id: the
    frame's arrays when the job had no output path; stats: the renderer's counts;
    worker: "host:pid" of the process that ran it."""
    index: int
    name: str
    ok: bool
    error: str = None
    seconds: float = 0.0
    files: list = field(default_factory=list)
    color: np.ndarray = None
    depth: np.ndarray = None
    triangle_id: np.ndarray = None
    stats: dict = None
    worker: str = None
    encoded: dict = None          # {path: bytes} when the caller writes the files


def scene_key(scene):
    """A content hash of a Scene's arrays and tables: jobs that send the same scene as
    arrays reuse the worker's uploaded copy.  Cached on the scene (its arrays are
    read-only once built)."""
    cached = scene.__dict__.get("_content_key")
    if cached is not None:
        return cached
    h = hashlib.blake2b(digest_size=20)
    for name in ("positions", "normals", "triangles", "triangle_material", "vertex_material",
                 "triangle_cull", "uv", "triangle_texture", "triangle_lights"):
        arr = getattr(scene, name)
        h.update(name.encode() + (b"-" if arr is None else np.ascontiguousarray(arr).tobytes()))
    for tex in scene.textures:
        h.update(np.ascontiguousarray(tex.image).tobytes())
    h.update(pickle.dumps((scene.materials, scene.lights, scene.cameras,
                           [(t.wrap_s, t.wrap_t, t.components) for t in scene.textures])))
    scene.__dict__["_content_key"] = key = h.hexdigest()
    return key


def worker_renderer(device=None):
    """This process's Renderer for ``device``, made on first use and kept (call with _LOCK
    held)."""
    renderers = _STATE["renderers"]
    if device not in renderers:
        from .renderer import Renderer
        renderers[device] = Renderer(device)
    return renderers[device]


def worker_scene(scene):
    """The loaded Scene for a path or a Scene, from this process's cache when it has it
    (call with _LOCK held)."""
    from .scene.model import Scene
    from .scene.vrml import load
    cache = _STATE["scenes"]
    if isinstance(scene, Scene):
        key = ("arrays", scene_key(scene))
    elif isinstance(scene, SpilledScene):
        key = ("arrays", scene.key)
    else:
        path = os.path.abspath(os.fspath(scene))
        try:
            st = os.stat(path)
        except OSError as exc:
            from .errors import SceneError
            raise SceneError(f"{scene}: cannot read ({exc.strerror})") from None
        key = ("file", path, st.st_mtime_ns, st.st_size)
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    if isinstance(scene, SpilledScene):
        with open(scene.path, "rb") as f:
            loaded = pickle.load(f)
    else:
        loaded = scene if isinstance(scene, Scene) else load(scene)
    cache[key] = loaded
    while len(cache) > SCENES_PER_WORKER:
        cache.popitem(last=False)
    return loaded


def run_job(job, index=0, device=None, write=True, scene=None):
    """Run one job in this process; never raises for a bad job.  write=False returns the
    encoded files in ``result.encoded`` for the caller to write.  ``scene`` replaces
    ``job.scene`` (a Dask future resolved on the worker)."""
    from .output import frame_files, write_files
    start = time.perf_counter()
    where = f"{os.uname().nodename}:{os.getpid()}"
    if not isinstance(job, Job):                  # an entry that was not a valid job
        return JobResult(index, "invalid job", False, error=str(job), worker=where)
    try:
        with _LOCK:
            loaded = worker_scene(scene if scene is not None else job.scene)
            frame = worker_renderer(device).render(loaded, job.width, job.height,
                                                   camera=job.resolve_camera(loaded),
                                                   **job.options)
        result = JobResult(index, job.name, True, stats=frame.stats, worker=where)
        files = frame_files(frame, job.output, job.depth_out, job.id_out, job.ascii)
        if not files:
            result.color, result.depth, result.triangle_id = (frame.color, frame.depth,
                                                              frame.triangle_id)
        elif write:
            write_files(files)
            result.files = list(files)
        else:
            result.encoded = files
            result.files = list(files)
    except Exception as exc:         # a bad job is a failed result; the batch goes on
        result = JobResult(index, getattr(job, "name", str(index)), False,
                           error=_describe(exc), worker=where)
    result.seconds = time.perf_counter() - start
    return result


def _describe(exc):
    if isinstance(exc, OSError) and exc.filename:
        return f"{type(exc).__name__}: {exc.filename}: {exc.strerror}"
    return f"{type(exc).__name__}: {exc}"


def is_dask_client(executor):
    return type(executor).__module__.split(".")[0] == "distributed"


def render_many(jobs, executor=None, device=None, write="worker", on_result=None):
    """Render ``jobs`` (Job objects, dicts as in a job file, or error strings) and return a
    JobResult per job, in job order.

    executor: None (this process, one job after another), a ``concurrent.futures``
    executor, or a ``dask.distributed.Client``.  write: "worker" writes each job's files in
    the process that rendered it (local pools; a cluster with a shared filesystem);
    "caller" sends the encoded files back and writes them here.  on_result(result) is
    called as each job finishes, in completion order (progress)."""
    if write not in ("worker", "caller"):
        raise RenderOptionError(f"write {write!r}: use 'worker' or 'caller'")
    prepared = [_prepare(j) for j in jobs]
    worker_writes = write == "worker"
    results = [None] * len(prepared)
    spilled = []                         # temporary scene files of a process pool

    def finish(result):
        if result.encoded:
            try:
                from .output import write_files
                write_files(result.encoded)
            except OSError as exc:
                result.ok, result.error = False, _describe(exc)
            result.encoded = None
        results[result.index] = result
        if on_result is not None:
            on_result(result)

    if executor is None:
        for i, job in enumerate(prepared):
            finish(run_job(job, i, device, worker_writes))
        return results
    if is_dask_client(executor):
        futures = _submit_dask(executor, prepared, device, worker_writes)
        from distributed import as_completed
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed
        if isinstance(executor, ProcessPoolExecutor):
            prepared, spilled = _spill_scenes(prepared)
        futures = {executor.submit(run_job, job, i, device, worker_writes): i
                   for i, job in enumerate(prepared)}
    try:
        for fut in as_completed(list(futures)):
            i = futures[fut]
            try:
                result = fut.result()
            except Exception as exc:     # the worker died or the job could not travel
                result = JobResult(i, getattr(prepared[i], "name", str(i)), False,
                                   error=f"worker failed: {_describe(exc)}")
            finish(result)
    finally:
        for path in spilled:
            os.unlink(path)
    return results


@dataclass(frozen=True)
class SpilledScene:
    """A Scene written once to a local file for a process pool: each job carries this
    small reference instead of pickling the scene's arrays again."""
    path: str
    key: str


def _spill_scenes(jobs):
    import tempfile
    from .scene.model import Scene
    spilled, out = {}, []
    for job in jobs:
        if isinstance(job, Job) and isinstance(job.scene, Scene):
            key = scene_key(job.scene)
            if key not in spilled:
                fd, path = tempfile.mkstemp(prefix="clraster-scene-", suffix=".pickle")
                with os.fdopen(fd, "wb") as f:
                    pickle.dump(job.scene, f, protocol=pickle.HIGHEST_PROTOCOL)
                spilled[key] = SpilledScene(path, key)
            job = replace(job, scene=spilled[key])
        out.append(job)
    return out, [s.path for s in spilled.values()]


def _prepare(job):
    if isinstance(job, dict):
        try:
            return Job.from_dict(job)
        except RenderOptionError as exc:
            return str(exc)
    return job


def _submit_dask(client, jobs, device, worker_writes):
    """Submit to Dask: a Scene given as arrays is scattered to the workers once and shared
    by every job that renders it; file paths travel as they are."""
    from .scene.model import Scene
    scattered, futures = {}, {}
    for i, job in enumerate(jobs):
        scene_ref = None
        if isinstance(job, Job) and isinstance(job.scene, Scene):
            key = scene_key(job.scene)
            if key not in scattered:
                scattered[key] = client.scatter(job.scene, broadcast=True, hash=False)
            scene_ref, job = scattered[key], replace(job, scene=None)
        fut = client.submit(run_job, job, i, device, worker_writes, scene_ref, pure=False,
                            key=f"clraster-job-{i}-{os.getpid()}-{time.monotonic_ns()}")
        futures[fut] = i
    return futures


def local_pool(processes):
    """A pool of ``processes`` fresh worker processes (spawned, so no OpenCL state is
    inherited), each told to use its share of the CPU cores through PoCL."""
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing
    threads = max(1, (os.cpu_count() or 1) // max(int(processes), 1))
    return ProcessPoolExecutor(max_workers=int(processes),
                               mp_context=multiprocessing.get_context("spawn"),
                               initializer=_limit_threads, initargs=(threads,))


def _limit_threads(threads):
    os.environ.setdefault("POCL_MAX_PTHREAD_COUNT", str(threads))


def connect(scheduler):
    """A dask.distributed Client for ``scheduler`` ("tcp://HOST:8786")."""
    try:
        from distributed import Client
    except ImportError:
        raise RenderOptionError("--scheduler needs Dask: pip install 'clraster[distributed]'") \
            from None
    try:
        return Client(scheduler, timeout="20s")
    except (OSError, TimeoutError) as exc:
        raise RenderOptionError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None


def worker_stats():
    """What this worker process holds: renderers, cached scenes, and their scene uploads
    and kernel builds so far (run it as a task to see that a worker made them once)."""
    with _LOCK:
        renderers = _STATE["renderers"]
        return {"worker": f"{os.uname().nodename}:{os.getpid()}",
                "renderers": len(renderers), "scenes": len(_STATE["scenes"]),
                "uploads": sum(r.uploads for r in renderers.values()),
                "builds": sum(r.programs.builds for r in renderers.values())}
