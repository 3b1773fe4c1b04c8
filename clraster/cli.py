"""Command line: ``clraster render`` and ``clraster devices``."""
import argparse
import sys

from .errors import ClrasterError


class _Parser(argparse.ArgumentParser):
    def error(self, message):            # one line on stderr, exit status 2
        sys.stderr.write(f"clraster: {message}\n")
        sys.exit(2)


def _size(text):
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size {text!r}: use WxH, e.g. 640x480") from None
    return w, h


def build_parser():
    p = _Parser(prog="clraster", description="OpenCL tile rasterizer: VRML 1.0 to PPM")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    r = sub.add_parser("render", help="render a VRML 1.0 file to a PPM image")
    r.add_argument("scene")
    r.add_argument("-o", "--output", required=True, help="output .ppm file")
    r.add_argument("--size", type=_size, default=(640, 480), help="WxH (default 640x480)")
    r.add_argument("--shading", choices=("flat", "gouraud", "phong"), default="phong")
    r.add_argument("--projection", choices=("perspective", "parallel"), default=None)
    r.add_argument("--near", type=float, default=None)
    r.add_argument("--far", type=float, default=None)
    r.add_argument("--ambient", type=float, default=0.2)
    r.add_argument("--cull", choices=("auto", "back", "none"), default="auto")
    r.add_argument("--attenuation", action="store_true",
                   help="point lights fall off as 1/d^2 (the course text's model)")
    r.add_argument("--texture-filter", choices=("nearest", "bilinear", "mipmap"),
                   default="mipmap", help="texture sampling (default: mipmap, trilinear)")
    r.add_argument("--device", default=None, help="'P:D' index or a device name substring")
    r.add_argument("--ascii", action="store_true", help="write P3 instead of P6")
    q = r.add_argument_group("quality settings (each a compiled kernel variant)")
    q.add_argument("--samples", type=int, choices=(1, 4, 16), default=1,
                   help="antialiasing samples per pixel")
    q.add_argument("--interpolation", choices=("perspective", "affine"), default="perspective")
    q.add_argument("--depth-format", choices=("reversed", "zw", "int24", "int16", "view_z"),
                   default="reversed")
    q.add_argument("--subpixel-bits", type=int, choices=(4, 8), default=8)
    q.add_argument("--fast-math", action="store_true",
                   help="-cl-fast-relaxed-math and an approximate specular power")
    sub.add_parser("devices", help="list OpenCL devices")
    b = sub.add_parser("bench", help="speed against error of every quality setting")
    b.add_argument("--quick", action="store_true", help="fewer settings and runs (< 1 min)")
    b.add_argument("--size", type=_size, default=None,
                   help="WxH (default 256x192; 160x120 with --quick)")
    b.add_argument("--csv", default=None, help="write the rows as CSV")
    b.add_argument("--markdown", default=None, help="write the table as Markdown")
    b.add_argument("--plot", default=None, help="PNG of time against error (matplotlib)")
    b.add_argument("--device", default=None, help="'P:D' index or a device name substring")
    b.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        if args.command == "devices":
            from .device import devices
            for d in devices():
                print(d)
            return 0
        if args.command == "bench":
            from .bench import main as bench_main
            return bench_main(args)
        if args.command == "render":
            from .ppm import write_ppm
            from .renderer import Renderer
            from .scene.vrml import load
            scene = load(args.scene)
            for w in scene.warnings:
                sys.stderr.write(f"clraster: warning: {w}\n")
            w, h = args.size
            frame = Renderer(args.device).render(
                scene, width=w, height=h, shading=args.shading, near=args.near, far=args.far,
                ambient=args.ambient, cull=args.cull, projection=args.projection,
                attenuation=args.attenuation, texture_filter=args.texture_filter,
                samples=args.samples, interpolation=args.interpolation,
                depth_format=args.depth_format, subpixel_bits=args.subpixel_bits,
                fast_math=args.fast_math)
            write_ppm(args.output, frame.color, ascii=args.ascii)
            return 0
        build_parser().print_help(sys.stderr)
        return 2
    except ClrasterError as exc:
        sys.stderr.write(f"clraster: {exc}\n".replace("\n", " ").rstrip() + "\n")
        return 2
    except OSError as exc:
        sys.stderr.write(f"clraster: {exc}\n")
        return 2


if __name__ == "__main__":
    sys.exit(main())
