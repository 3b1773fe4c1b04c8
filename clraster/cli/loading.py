"""The load budget flags every command that reads a world shares: ``--max-triangles N`` and
``--confine DIR`` (the fields of :class:`clraster.limits.LoadLimits` a user most often
sets), and their translation into ``clraster.load`` keywords."""
import argparse
import math
import os

from ..errors import quote
from ..limits import DEFAULT_LIMITS


#: characters of a bad flag value repeated in its error message
ECHO_CHARS = 200


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{quote(text, ECHO_CHARS)}: give a positive whole "
                                         "number")
    return value


def _folder(text):
    if not os.path.isdir(text):          # False for a missing path or a NUL in the name
        raise argparse.ArgumentTypeError(f"{quote(text, ECHO_CHARS)}: not an existing folder")
    return text


def positive_seconds(text):
    """A finite number of seconds > 0 (``--timeout``)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{quote(text, ECHO_CHARS)}: give a number of seconds > 0")
    return value


def add_load_options(parser):
    g = parser.add_argument_group("load budgets (for worlds from untrusted sources)")
    g.add_argument("--max-triangles", type=_positive_int, default=None, metavar="N",
                   help="refuse a world that expands to more triangles than this, counted "
                        "while it is built (DEF/USE and inlines included; default "
                        f"{DEFAULT_LIMITS.max_triangles:,})")
    g.add_argument("--confine", type=_folder, default=None, metavar="DIR",
                   help="read textures and inlines only from inside DIR; others are "
                        "refused with a warning (default: no restriction)")


def load_kwargs(args):
    """The ``clraster.load`` keywords the namespace sets ({} when neither flag was given)."""
    return {name: getattr(args, name) for name in ("max_triangles", "confine")
            if getattr(args, name, None) is not None}


def load_limits(args):
    """The namespace's budgets as one picklable :class:`LoadLimits` (for batch workers)."""
    return DEFAULT_LIMITS.with_overrides(**load_kwargs(args))

