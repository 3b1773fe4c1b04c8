"""Running jobs: in this process, in a ``concurrent.futures`` executor or on Dask workers.

Every process keeps one :class:`Renderer` per device and the last few scenes it loaded, so
the OpenCL context, the compiled kernels and the scene's device buffers are made once per
worker process, not once per job.  Threads of one process (a thread pool, a Dask worker
with several threads) share them: rendering takes the process's lock (PoCL already spreads
one frame over every core), while encoding and writing the files run outside it.  Results
come back in job order; a job that fails becomes a failed :class:`JobResult` and the others
go on.

:func:`local_pool` gives a :class:`WorkerPool`: worker processes that the batch outlives.
A worker that dies (the kernel's out-of-memory killer, a crash) is replaced and its job is
run once more; a job past ``timeout`` seconds has its worker stopped and replaced, and is
reported failed."""
import hashlib
import math
import os
import pickle
import platform
import signal
import threading
import time
from collections import deque, OrderedDict
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ClrasterError, RenderOptionError
from .jobs import Job
from ..limits import LoadLimits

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
        from ..renderer import Renderer
        renderers[device] = Renderer(device)
    return renderers[device]


def worker_scene(scene, limits=None):
    """The loaded Scene for a path or a Scene, from this process's cache when it has it
    (call with _LOCK held).  ``limits``: the load budgets (a :class:`LoadLimits`) a file is
    read under."""
    from ..scene.model import Scene
    from ..scene.vrml import load
    cache = _STATE["scenes"]
    if isinstance(scene, Scene):
        key = ("arrays", scene_key(scene))
    elif isinstance(scene, SpilledScene):
        key = ("arrays", scene.key)
    else:
        path = os.path.abspath(os.fspath(scene))
        try:
            st = os.stat(path)
        except (OSError, ValueError) as exc:         # ValueError: a NUL in a job file's name
            from ..errors import SceneError
            raise SceneError(f"{scene}: cannot read "
                             f"({getattr(exc, 'strerror', None) or exc})") from None
        key = ("file", path, st.st_mtime_ns, st.st_size, limits)
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    if isinstance(scene, SpilledScene):
        with open(scene.path, "rb") as f:
            loaded = pickle.load(f)
    else:
        loaded = scene if isinstance(scene, Scene) else load(scene, limits=limits)
    cache[key] = loaded
    while len(cache) > SCENES_PER_WORKER:
        cache.popitem(last=False)
    return loaded


def run_job(job, index=0, device=None, write=True, scene=None, limits=None):
    """Run one job in this process; never raises for a bad job.  write=False returns the
    encoded files in ``result.encoded`` for the caller to write.  ``scene`` replaces
    ``job.scene`` (a Dask future resolved on the worker); ``limits``: the load budgets."""
    from ..images.output import frame_files, write_files
    start = time.perf_counter()
    where = f"{platform.node()}:{os.getpid()}"
    if not isinstance(job, Job):                  # an entry that was not a valid job
        return JobResult(index, "invalid job", False, error=str(job), worker=where)
    try:
        with _LOCK:
            loaded = worker_scene(scene if scene is not None else job.scene, limits)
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


def render_many(jobs, executor=None, device=None, write="worker", on_result=None, *,
                limits=None, timeout=None, retries=1):
    """Render ``jobs`` (Job objects, dicts as in a job file, or error strings) and return a
    JobResult per job, in job order.

    executor: None (this process, one job after another), a :class:`WorkerPool` (see
    :func:`local_pool`), another ``concurrent.futures`` executor, or a
    ``dask.distributed.Client`` (a ``ProcessPoolExecutor`` fails every pending job with
    BrokenProcessPool once one of its workers dies; a WorkerPool replaces the worker).
    write: "worker" writes each job's files in the process that rendered it (local pools;
    a cluster with a shared filesystem); "caller" sends the encoded files back and writes
    them here.  on_result(result) is called as each job finishes, in completion order
    (progress).

    limits: the :class:`LoadLimits` every job's scene file is loaded under (default
    ``DEFAULT_LIMITS``).  timeout: seconds a job may take in its worker (loading,
    rendering, writing); a job past it is reported failed and its worker process is
    stopped and replaced.  It needs worker processes this call can stop: executor None
    (the jobs then run one after another in a child process) or a WorkerPool.  retries:
    how many more times a job runs when its worker process dies under it (a WorkerPool)."""
    if write not in ("worker", "caller"):
        raise RenderOptionError(f"write {write!r}: use 'worker' or 'caller'")
    if limits is not None and not isinstance(limits, LoadLimits):
        raise RenderOptionError(f"limits {limits!r}: give a clraster.LoadLimits")
    if timeout is not None:
        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) \
                or not math.isfinite(timeout) or not 0 < timeout <= MAX_TIMEOUT_S:
            raise RenderOptionError(f"timeout {timeout!r}: give a number of seconds, above 0 "
                                    f"and at most {MAX_TIMEOUT_S:g}")
        if executor is not None and not isinstance(executor, WorkerPool):
            raise RenderOptionError(
                "timeout: a job past it is stopped by ending its worker process, which "
                "needs executor=None or a clraster.frames.workers.local_pool(); this executor's "
                "workers cannot be stopped from here")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise RenderOptionError(f"retries {retries!r}: give a whole number >= 0")
    prepared = [_prepare(j) for j in jobs]
    worker_writes = write == "worker"
    results = [None] * len(prepared)

    def finish(result):
        if result.encoded:
            try:
                from ..images.output import write_files
                write_files(result.encoded)
            except (OSError, ClrasterError) as exc:
                result.ok, result.error = False, _describe(exc)
            result.encoded = None
        results[result.index] = result
        if on_result is not None:
            on_result(result)

    if executor is None and timeout is None:
        for i, job in enumerate(prepared):
            finish(run_job(job, i, device, worker_writes, limits=limits))
        return results
    own_pool = executor is None          # a timeout with no executor: one child process
    if own_pool:
        executor = WorkerPool(1)
    spilled = []                         # temporary scene files of a process pool
    try:
        if isinstance(executor, WorkerPool):
            prepared, spilled = _spill_scenes(prepared)
            _run_on_pool(executor, prepared, device, worker_writes, limits, timeout, retries,
                         finish)
            return results
        if is_dask_client(executor):
            futures = _submit_dask(executor, prepared, device, worker_writes, limits)
            from distributed import as_completed
        else:
            from concurrent.futures import ProcessPoolExecutor, as_completed
            if isinstance(executor, ProcessPoolExecutor):
                prepared, spilled = _spill_scenes(prepared)
            futures = {executor.submit(run_job, job, i, device, worker_writes, None, limits): i
                       for i, job in enumerate(prepared)}
        for fut in as_completed(list(futures)):
            i = futures[fut]
            try:
                result = fut.result()
            except Exception as exc:     # the worker died or the job could not travel
                result = JobResult(i, getattr(prepared[i], "name", str(i)), False,
                                   error=f"worker failed: {_describe(exc)}")
            finish(result)
        return results
    finally:
        if own_pool:
            executor.shutdown()
        for path in spilled:
            os.unlink(path)


def _run_on_pool(pool, jobs, device, worker_writes, limits, timeout, retries, finish):
    def done(index, outcome):
        kind, value = outcome
        if kind == "ok":
            finish(value)
        else:
            finish(JobResult(index, getattr(jobs[index], "name", str(index)), False,
                             error=value))

    pool.run([(run_job, (job, i, device, worker_writes, None, limits))
              for i, job in enumerate(jobs)], done, timeout, retries)


@dataclass(frozen=True)
class SpilledScene:
    """A Scene written once to a local file for a process pool: each job carries this
    small reference instead of pickling the scene's arrays again."""
    path: str
    key: str


def _spill_scenes(jobs):
    import tempfile
    from ..scene.model import Scene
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


def _submit_dask(client, jobs, device, worker_writes, limits):
    """Submit to Dask: a Scene given as arrays is scattered to the workers once and shared
    by every job that renders it; file paths travel as they are."""
    from ..scene.model import Scene
    scattered, futures = {}, {}
    for i, job in enumerate(jobs):
        scene_ref = None
        if isinstance(job, Job) and isinstance(job.scene, Scene):
            key = scene_key(job.scene)
            if key not in scattered:
                scattered[key] = client.scatter(job.scene, broadcast=True, hash=False)
            scene_ref, job = scattered[key], replace(job, scene=None)
        fut = client.submit(run_job, job, i, device, worker_writes, scene_ref, limits,
                            pure=False,
                            key=f"clraster-job-{i}-{os.getpid()}-{time.monotonic_ns()}")
        futures[fut] = i
    return futures


def local_pool(processes):
    """A :class:`WorkerPool` of ``processes`` fresh worker processes (spawned, so no OpenCL
    state is inherited), each told to use its share of the CPU cores through PoCL."""
    return WorkerPool(processes)


#: the longest per-job timeout (the operating system's waits take at most ~24 days)
MAX_TIMEOUT_S = 1e6

#: seconds a new worker process may take to start (interpreter, imports) before a job's
#: ``timeout`` starts counting; past both, the job is reported failed as timed out
WORKER_START_S = 60.0
#: seconds a worker asked to stop may take before it is killed
WORKER_STOP_S = 5.0


class WorkerPool:
    """Worker processes on this machine for :func:`render_many`, one job at a time each.

    Unlike a ``ProcessPoolExecutor``, whose every pending job fails with BrokenProcessPool
    once one worker dies, a dead worker here costs only the job it was running: the worker
    is replaced and the job runs again (``retries`` times), then is reported failed.  A job
    past its ``timeout`` has its worker killed and replaced.  Workers start on first use and
    are kept (with their renderer and cached scenes) until :meth:`shutdown`; on Linux they
    also end with the thread that started them.  One thread at a time runs jobs on a pool."""

    def __init__(self, processes, threads_per_worker=None):
        if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
            raise RenderOptionError(f"processes {processes!r}: need at least 1")
        import multiprocessing
        self.processes = processes
        self.threads_per_worker = threads_per_worker or max(
            1, (os.cpu_count() or 1) // processes)
        self._context = multiprocessing.get_context("spawn")
        self._idle = []
        self.replaced = 0                # workers that died or were stopped, and replaced

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.shutdown()

    def _start(self):
        return _Worker(self._context, self.threads_per_worker)

    def run(self, tasks, on_done, timeout=None, retries=1):
        """Run each ``(function, args)`` of ``tasks`` (picklable; the function must not
        raise) in a worker and call ``on_done(index, (kind, value))`` here as each ends:
        ("ok", return value), ("error", message: it could not be sent or its result could
        not come back), ("died", message) or ("timeout", message)."""
        queue = deque(range(len(tasks)))
        tries = [0] * len(tasks)
        busy = []
        try:
            while queue or busy:
                while queue and len(busy) < self.processes:
                    index = queue.popleft()
                    worker = self._take()
                    try:
                        payload = pickle.dumps(tasks[index], protocol=pickle.HIGHEST_PROTOCOL)
                    except Exception as exc:
                        self._idle.append(worker)
                        on_done(index, ("error", f"the job cannot be sent to a worker "
                                                 f"process: {_describe(exc)}"))
                        continue
                    worker.assign(index, payload, timeout)
                    busy.append(worker)
                if busy:
                    self._wait(busy)
                now = time.monotonic()
                for worker in list(busy):
                    outcome = worker.collect()
                    if outcome is None and worker.deadline is not None and now >= worker.deadline:
                        outcome = ("timeout", f"took longer than {timeout:g} s "
                                              "and its worker process was stopped")
                        worker.kill()
                    if outcome is None:
                        continue
                    busy.remove(worker)
                    index = worker.task
                    worker.task = None
                    if outcome[0] == "died":
                        self.replaced += 1
                        tries[index] += 1
                        if tries[index] <= retries:
                            queue.appendleft(index)
                            continue
                        if tries[index] > 1:
                            outcome = ("died", outcome[1] + (", on both tries" if tries[index] == 2
                                                             else f", on all {tries[index]} tries"))
                    elif outcome[0] == "timeout":
                        self.replaced += 1
                    else:
                        self._idle.append(worker)
                    on_done(index, outcome)
        finally:
            for worker in busy:          # interrupted: their jobs are abandoned
                worker.kill()

    def _take(self):
        while self._idle:
            worker = self._idle.pop()
            if worker.process.is_alive():
                return worker
            worker.kill()
        return self._start()

    @staticmethod
    def _wait(busy):
        """Until a busy worker sends something, ends, or reaches its deadline."""
        from multiprocessing.connection import wait
        waits = [w.deadline for w in busy if w.deadline is not None]
        wait_s = max(0.0, min(waits) - time.monotonic()) if waits else None
        wait([w.conn for w in busy] + [w.process.sentinel for w in busy], wait_s)

    def shutdown(self, wait=True):
        """Stop every worker (each finishes its current job when ``wait``)."""
        idle, self._idle = self._idle, []
        for worker in idle:
            worker.stop()
        for worker in idle:
            worker.process.join(WORKER_STOP_S if wait else 0)
            worker.kill()


class _Worker:
    """One worker process and the pipe to it (used by WorkerPool in the calling thread)."""

    def __init__(self, context, threads):
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker_main,
                                       args=(child, threads, os.getpid()),
                                       name="clraster-worker", daemon=True)
        self.process.start()
        child.close()
        self.ready = False
        self.task = None
        self.deadline = None
        self._timeout = None

    def assign(self, index, payload, timeout):
        self.task, self._timeout = index, timeout
        if timeout is None:
            self.deadline = None
        else:
            self.deadline = time.monotonic() + timeout + (0 if self.ready else WORKER_START_S)
        try:
            self.conn.send_bytes(payload)
        except OSError:                  # it died while idle: collect() reports it
            pass

    def collect(self):
        """The outcome of the current job once it has one, else None."""
        try:
            while self.conn.poll():
                message = self.conn.recv()
                if message == "ready":
                    self.ready = True
                    if self._timeout is not None:
                        self.deadline = time.monotonic() + self._timeout
                    continue
                return message
        except (EOFError, OSError):
            pass                         # the pipe closed: the process ended
        if self.process.is_alive():
            return None
        self.process.join()
        self.conn.close()
        return ("died", _death(self.process.exitcode))

    def stop(self):
        try:
            self.conn.send_bytes(pickle.dumps(None))
        except OSError:
            pass

    def kill(self):
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.conn.close()


def _death(exitcode):
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        hint = (" (as the system's out-of-memory killer does)" if -exitcode == signal.SIGKILL
                else "")
        return f"its worker process was killed by {name}{hint}"
    return f"its worker process ended unexpectedly (exit status {exitcode})"


def _worker_main(conn, threads, parent_pid):
    """A WorkerPool worker: run the tasks that come down the pipe until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # Ctrl-C is the parent's to handle
    _end_with_parent(parent_pid)
    _limit_threads(threads)
    conn.send("ready")
    while True:
        try:
            payload = conn.recv_bytes()
        except (EOFError, OSError):      # the parent went away
            return
        try:
            task = pickle.loads(payload)
            if task is None:
                return
            function, args = task
            outcome = ("ok", function(*args))
        except Exception as exc:
            outcome = ("error", f"worker failed: {_describe(exc)}")
        try:
            conn.send(outcome)
        except (EOFError, OSError):
            return
        except Exception as exc:         # the result could not be pickled
            conn.send(("error", f"the result cannot come back: {_describe(exc)}"))


def _end_with_parent(parent_pid):
    """On Linux, have the kernel kill this worker when the process that started it ends (a
    SIGKILL or SIGTERM there skips the pool's shutdown; a hung job would live on)."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        if libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) != 0:
            return
    except (OSError, AttributeError):    # not Linux: the pipe's end stops an idle worker
        return
    if os.getppid() != parent_pid:       # the parent ended before the request was made
        os._exit(1)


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
    except (OSError, TimeoutError, ValueError) as exc:     # ValueError: a malformed address
        raise RenderOptionError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None


def worker_stats():
    """What this worker process holds: renderers, cached scenes, and their scene uploads
    and kernel builds so far (run it as a task to see that a worker made them once)."""
    with _LOCK:
        renderers = _STATE["renderers"]
        return {"worker": f"{platform.node()}:{os.getpid()}",
                "renderers": len(renderers), "scenes": len(_STATE["scenes"]),
                "uploads": sum(r.uploads for r in renderers.values()),
                "builds": sum(r.programs.builds for r in renderers.values())}
