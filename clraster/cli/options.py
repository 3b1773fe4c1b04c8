"""Option groups shared by the commands, and their translation into API arguments."""
import argparse
import sys
from dataclasses import fields

from ..errors import RenderOptionError, printable
from ..options import RenderOptions, convert_text
from ..values import parse_size, parse_vector
from ..frames.camera_spec import CameraSpec


class Parser(argparse.ArgumentParser):
    def error(self, message):            # one escaped line on stderr, exit status 2
        sys.stderr.write(f"clraster: {printable(message)}\n")
        sys.exit(2)


def _size(text):
    try:
        return parse_size(text)
    except RenderOptionError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _vector(text):
    try:
        return parse_vector(text)
    except RenderOptionError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _flag(f):
    """(flags, dest, argparse settings) of the command-line flag of RenderOptions field
    ``f``: its choices, type, default and help text come from the field."""
    meta = f.metadata
    flag = "--" + f.name.replace("_", "-")
    settings = dict(default=f.default, help=RenderOptions.describe(f.name))
    if meta["kind"] is bool:
        settings["action"] = "store_true" if not f.default else argparse.BooleanOptionalAction
    else:
        settings["type"] = _text_of(f.name)
        if meta["choices"] is not None:
            settings["choices"] = meta["choices"]
        if meta["unit"] and meta["kind"] is float:
            settings["metavar"] = meta["kind"].__name__.upper()
    return (flag,), f.name, settings


def _text_of(name):
    """An argparse type converting text to option ``name``'s kind, with its message."""
    kind = RenderOptions.__dataclass_fields__[name].metadata["kind"]

    def convert(text):
        try:
            value = convert_text(name, text)
            if kind is not str:
                RenderOptions(**{name: value})         # range and finiteness, here
            return int(value) if kind is int else value
        except RenderOptionError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    convert.__name__ = kind.__name__
    return convert


#: (flags, Renderer.render keyword, argparse settings) of every RenderOptions field, the
#: lighting and view settings, then the quality settings (each a compiled kernel variant)
RENDER_FLAGS = [_flag(f) for f in fields(RenderOptions)
                if f.metadata["role"] in ("view", "model")]
QUALITY_FLAGS = [_flag(f) for f in fields(RenderOptions)
                 if f.metadata["role"] in ("sampling", "quality")]


def add_render_options(p, size=(640, 480), as_defaults=False):
    """--size, shading, projection, ... and the quality settings.  as_defaults: leave
    unset options out of the namespace (batch: job files override them)."""
    def add(group, flags, dest, settings):
        settings = dict(settings)
        if as_defaults:
            settings["default"] = argparse.SUPPRESS
        group.add_argument(*flags, dest=dest, **settings)
    add(p, ("--size",), "size", dict(type=_size, default=size,
                                      help=f"WxH (default {size[0]}x{size[1]})"))
    for flags, dest, settings in RENDER_FLAGS:
        add(p, flags, dest, settings)
    p.add_argument("--device", default=None, help="'P:D' index or a device name substring")
    q = p.add_argument_group("quality settings (each a compiled kernel variant)")
    for flags, dest, settings in QUALITY_FLAGS:
        add(q, flags, dest, settings)


def render_options(args):
    """The Renderer.render keywords the namespace holds."""
    return {dest: getattr(args, dest) for _, dest, _ in RENDER_FLAGS + QUALITY_FLAGS
            if hasattr(args, dest)}


def add_camera_options(p, position=True):
    g = p.add_argument_group("camera (overrides the world's camera)")
    if position:
        g.add_argument("--camera-position", type=_vector, metavar="X,Y,Z", default=None)
        g.add_argument("--look-at", type=_vector, metavar="X,Y,Z", default=None,
                       help="the point to aim at (default with --camera-position: the "
                            "scene's centre)")
    g.add_argument("--up", type=_vector, metavar="X,Y,Z", default=None,
                   help="the world direction kept up (default: the axis nearest the world "
                        "camera's up, else 0,1,0)")
    kind = g.add_mutually_exclusive_group()
    kind.add_argument("--fov", type=float, metavar="DEG", default=None,
                      help="perspective camera with this vertical field of view")
    kind.add_argument("--height", type=float, metavar="H", default=None, dest="view_height",
                      help="orthographic camera this many world units high")
    if position:
        g.add_argument("--fit", action="store_true",
                       help="frame the bounding box from the resulting view direction")


def camera_spec(args):
    return CameraSpec(position=getattr(args, "camera_position", None),
                      look_at=getattr(args, "look_at", None), up=args.up, fov_deg=args.fov,
                      view_height=args.view_height, fit=getattr(args, "fit", False))


def add_quiet(p):
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress line and no summary (errors are still printed)")


def warn(messages):
    """Each warning as one escaped, capped line on stderr (a warning may quote a file)."""
    for w in messages:
        sys.stderr.write(f"clraster: warning: {printable(w)}\n")
