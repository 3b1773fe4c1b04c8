"""``clraster batch JOBS.json|JOBS.csv|SCENE... --out-dir DIR``: many images, one summary.

Each input is a job file, a scene file (rendered from its own camera), or a folder of scene
files.  A job that fails is reported on its own line and the others go on; the exit status
is 1 when any failed.
With ``--jobs N`` a worker process that dies (the out-of-memory killer) is replaced and its
job runs once more; ``--timeout S`` stops a job that takes longer and reports it failed."""
import sys
import time
from pathlib import Path

from ..errors import printable
from .loading import add_load_options, load_limits, positive_seconds
from .render import median_profile, profile_table
from .options import add_quiet, add_render_options, render_options

#: the files a folder given to batch contributes: VRML worlds, plain or gzip-compressed
SCENE_SUFFIXES = (".wrl", ".wrl.gz", ".wrz")


def add_parser(sub):
    b = sub.add_parser("batch", help="render many scenes and views (job files or scenes)")
    b.add_argument("inputs", nargs="+", metavar="JOBS_OR_SCENE",
                   help="job files (.json, .csv), scene files, and folders (every "
                        ".wrl, .wrl.gz and .wrz file in them)")
    b.add_argument("--out-dir", default=".", help="folder for relative and automatic output "
                                                  "names (default: the current folder)")
    b.add_argument("--format", choices=("png", "ppm", "jpg"), default="png",
                   help="format of automatic output names (default png)")
    where = b.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=int, default=1, metavar="N",
                       help="worker processes on this machine (default 1: this process)")
    where.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                       help="run on a Dask cluster (pip install 'clraster[distributed]')")
    b.add_argument("--write-on-workers", action="store_true",
                   help="with --scheduler: workers write the files themselves (needs a "
                        "filesystem shared with them); default: images come back here")
    b.add_argument("--timeout", type=positive_seconds, default=None, metavar="SECONDS",
                   help="a job taking longer (load, render, write) is stopped and reported "
                        "failed; its worker process is replaced (default: no limit; runs "
                        "jobs in a worker process even with --jobs 1; not with --scheduler)")
    add_render_options(b, as_defaults=True)
    add_load_options(b)
    add_quiet(b)
    b.set_defaults(run=run)


def collect_jobs(args):
    """Jobs (or error messages) from the inputs, in the order given."""
    from ..frames.jobs import Job, load_jobs, name_outputs, refuse_shared_outputs
    defaults = render_options(args)
    if hasattr(args, "size"):
        defaults["size"] = "%dx%d" % args.size
    out_dir = Path(args.out_dir)
    jobs = []
    for item in args.inputs:
        if Path(item).is_dir():
            scenes = sorted(p for p in Path(item).iterdir()
                            if p.is_file() and p.name.lower().endswith(SCENE_SUFFIXES))
            jobs.extend(Job.from_dict({"scene": str(p)}, defaults) for p in scenes)
        elif Path(item).suffix.lower() in (".json", ".csv"):
            jobs.extend(load_jobs(item, defaults, out_dir))
        else:
            jobs.append(Job.from_dict({"scene": item}, defaults))
    return refuse_shared_outputs(name_outputs(jobs, out_dir, "." + args.format))


def run(args):
    from ..errors import RenderOptionError
    from ..images.output import check_names
    from ..progress import Progress
    from ..frames.workers import connect, local_pool, render_many
    if args.jobs < 1:
        raise RenderOptionError(f"--jobs {args.jobs}: need at least 1")
    if args.timeout is not None and args.scheduler:
        raise RenderOptionError("--timeout works with local workers (--jobs); a Dask "
                                "cluster's tasks cannot be stopped from here")
    limits = load_limits(args)
    check_names("x." + args.format)
    jobs = collect_jobs(args)
    progress = Progress(len(jobs), "jobs", "jobs/s", quiet=args.quiet)
    failures = []

    def report(result):
        if not result.ok:
            failures.append(result)
            if progress.enabled:
                sys.stderr.write("\r\033[K")
            sys.stderr.write("clraster: " + printable(
                f"job {result.index + 1} ({result.name}) failed: {result.error}") + "\n")
        progress.update(failed=0 if result.ok else 1)

    start = time.perf_counter()
    executor, write = None, "worker"
    if args.scheduler:
        executor = connect(args.scheduler)
        write = "worker" if args.write_on_workers else "caller"
    elif args.jobs > 1:
        executor = local_pool(args.jobs)
    try:
        results = render_many(jobs, executor, args.device, write, on_result=report,
                              limits=limits, timeout=args.timeout)
    finally:
        progress.close()
        if executor is not None:
            (executor.close if args.scheduler else executor.shutdown)()
    seconds = time.perf_counter() - start
    done = sum(r.ok for r in results)
    if not args.quiet:
        sys.stderr.write(printable(f"batch: {done} done, {len(results) - done} failed, "
                                   f"{seconds:.2f} s ({done / seconds:.2f} images/s)") + "\n")
    profiles = [r.stats["ms"] for r in results if r.ok and r.stats and "ms" in r.stats]
    if profiles:
        print(f"median of {len(profiles)} jobs")
        print(profile_table(median_profile(profiles)))
    return 1 if failures else 0
