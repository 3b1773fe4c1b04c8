"""Command line: ``clraster render|info|turntable|batch|devices|bench``.

Every command reports a bad input as one line on stderr and exits with status 2."""
import sys

from ..errors import ClrasterError
from . import batch, info, render, turntable
from .options import Parser, _size


def build_parser():
    p = Parser(prog="clraster", description="OpenCL tile rasterizer: VRML 1.0 worlds to images")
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


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help(sys.stderr)
        return 2
    try:
        return args.run(args)
    except ClrasterError as exc:
        sys.stderr.write(f"clraster: {exc}\n".replace("\n", " ").rstrip() + "\n")
        return 2
    except OSError as exc:
        sys.stderr.write(f"clraster: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("clraster: interrupted\n")
        return 130
