"""Command line: ``clraster render|info|turntable|batch|devices|bench``.

Every command ends in one of these exit statuses:

- 0: done (warnings, one line each, may have been printed);
- 1: ``batch`` only: some jobs failed (one line each, and the summary);
- 2: a bad input or option: one line on stderr, ``clraster: ...``, never a traceback;
- 130: interrupted (Ctrl-C);
- 141: stdout was closed early (``clraster info --json x.wrl | head``): nothing more is
  printed, which is what a shell reports for ``cat`` or ``grep`` ended by SIGPIPE (128 + 13).

Every line written to stderr goes through :func:`clraster.errors.printable`: control
characters from a file or a name are escaped and a line is capped, so a file can neither
drive the terminal nor forge a ``clraster:`` line."""
import os
import sys

from ..errors import ClrasterError, printable
from . import batch, info, render, turntable
from .options import Parser, _size, warn

#: exit status when the reader of stdout went away (128 + SIGPIPE, as a shell reports it)
EXIT_STDOUT_CLOSED = 141
EXIT_INTERRUPTED = 130


def build_parser():
    from .. import __version__
    p = Parser(prog="clraster", description="OpenCL tile rasterizer: VRML 1.0 worlds to images")
    p.add_argument("--version", action="version", version=f"clraster {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=Parser)
    render.add_parser(sub)
    info.add_parser(sub)
    turntable.add_parser(sub)
    batch.add_parser(sub)
    sub.add_parser("devices", help="list OpenCL devices").set_defaults(run=_devices)
    b = sub.add_parser("bench", help="speed against error of every quality setting")
    b.add_argument("--quick", action="store_true", help="fewer settings and runs (< 1 min)")
    b.add_argument("--size", type=_size, default=None,
                   help="WxH (default 256x192; 160x120 with --quick)")
    b.add_argument("--csv", default=None, help="write the rows as CSV")
    b.add_argument("--markdown", default=None, help="write the table as Markdown")
    b.add_argument("--plot", default=None, help="PNG of time against error (matplotlib)")
    b.add_argument("--device", default=None, help="'P:D' index or a device name substring")
    b.add_argument("--quiet", action="store_true", help="no progress lines")
    b.set_defaults(run=_bench)
    return p


def _devices(args):
    from ..device import devices
    for d in devices():
        print(d)
    return 0


def _bench(args):
    from ..bench import main as bench_main
    return bench_main(args)


def error_line(message):
    """Write ``clraster: MESSAGE`` to stderr as one escaped, capped line."""
    sys.stderr.write(f"clraster: {printable(message)}\n")


def _warning_line(message, category, filename, lineno, file=None, line=None):
    """warnings.showwarning for the CLI: one escaped line, as the loader's warnings."""
    warn([f"{category.__name__}: {message}"])


def main(argv=None):
    from ..images.fileio import cleanup_on_sigterm
    import warnings
    # started with stdout or stderr closed (``2>&-``): what would go there goes nowhere,
    # and the exit status still says how the command went
    if sys.stdout is None:
        sys.stdout = open(os.devnull, "w")
    if sys.stderr is None:
        sys.stderr = open(os.devnull, "w")
    shown, warnings.showwarning = warnings.showwarning, _warning_line
    try:
        return _main(argv, cleanup_on_sigterm)
    finally:
        warnings.showwarning = shown


def _main(argv, cleanup_on_sigterm):
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not hasattr(args, "run"):
            error_line("give a command: render, info, turntable, batch, devices or bench "
                       "(clraster --help lists them)")
            return 2
        with cleanup_on_sigterm():        # a SIGTERM mid-write leaves no temporary file
            status = args.run(args)
        sys.stdout.flush()                # a closed stdout is found here, not at exit
        return status
    except BrokenPipeError as exc:
        if _stdout_closed():
            return EXIT_STDOUT_CLOSED
        error_line(_os_message(exc))
        return 2
    except ClrasterError as exc:
        error_line(str(exc))
        return 2
    except OSError as exc:
        error_line(_os_message(exc))
        return 2
    except KeyboardInterrupt:
        error_line("interrupted")
        return EXIT_INTERRUPTED
    # Last resort for inputs that outgrow the machine before a budget catches them (the
    # loader's budgets are meant to); programming errors are not caught here.
    except MemoryError:
        error_line("out of memory: the input needs more than this machine has "
                   "(a smaller --size, or --max-triangles, refuses it sooner)")
        return 2
    except RecursionError:
        error_line("the input is nested too deeply to process")
        return 2


def _os_message(exc):
    """An OSError as 'PATH: reason' (the path the user gave, the OS's reason)."""
    if exc.filename is not None:
        text = f"{os.fsdecode(exc.filename)}: {exc.strerror or exc}"
        if exc.filename2 is not None:
            text += f" ({os.fsdecode(exc.filename2)})"
        return text
    return str(exc)


def _stdout_closed():
    """True when stdout is a pipe whose reader went away; then stdout is pointed at
    /dev/null so that the interpreter's last flush at exit does not fail again."""
    import select
    try:
        fd = sys.stdout.fileno()
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        gone = any(event & select.POLLERR for _, event in poller.poll(0))
    except (AttributeError, OSError, ValueError):    # stdout replaced or already closed
        return False
    if gone:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, fd)
        os.close(devnull)
    return gone
