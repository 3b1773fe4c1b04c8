"""Every render setting in one place: :class:`RenderOptions`.

Each field carries its default, its choices or range, its unit and its help text
(``dataclasses.field(metadata=...)``).  The command-line flags (``clraster.cli.options``), the
keys of job files (``clraster.frames.jobs``), the settings of ``clraster bench`` and the options the
reference ray caster honours are all generated from these fields, so a setting is named once.

Roles of the fields (``metadata["role"]``, see :meth:`RenderOptions.of_roles`):
  view      what is drawn: the same for the rasterizer and the exact reference
  model     an approximation of the lighting model (the reference computes it exactly)
  sampling  rays or samples per pixel (the reference samples the same way)
  quality   a compiled kernel variant that trades accuracy for speed (rasterizer only)
"""
import math
import numbers
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, Dict, Mapping, Optional, Tuple

from .errors import RenderOptionError, printable, quote

SHADING_CHOICES = ("flat", "gouraud", "phong")
PROJECTION_CHOICES = ("perspective", "parallel")
CULL_CHOICES = ("auto", "back", "none")
TEXTURE_FILTER_CHOICES = ("nearest", "bilinear", "mipmap")       # mipmap: trilinear
INTERPOLATION_CHOICES = ("perspective", "affine")
DEPTH_FORMAT_CHOICES = ("reversed", "zw", "int24", "int16", "view_z")
SAMPLES_CHOICES = (1, 4, 16)
SUBPIXEL_BITS_CHOICES = (4, 8)          # 8: the most the fixed-point range proof allows


def _option(default, help, *, kind, role, choices=None, unit=None, minimum=None,
            bench=None, compiled=False):
    """A field of RenderOptions.  kind: str, int, float or bool (what a text value from a
    command line or a CSV cell converts to); minimum: an exclusive lower bound ("> 0") or,
    as ("min", x), an inclusive one; bench: the prefix of this field's rows in
    ``clraster bench`` (a bool field: the row's name), None: not a bench setting;
    compiled: a field of the kernel Variant (clraster.pipeline.variants), rather than a
    uniform value or a choice of kernel features."""
    return field(default=default, metadata=dict(kind=kind, role=role, choices=choices,
                                                unit=unit, minimum=minimum, help=help,
                                                bench=bench, compiled=compiled))


@dataclass(frozen=True)
class RenderOptions:
    """The settings of one render; see each field's ``metadata["help"]`` (and
    ``RenderOptions.describe()``).  Invalid values raise :class:`RenderOptionError`."""
    shading: str = _option(
        "phong", "lighting per triangle (flat), per vertex (gouraud) or per pixel (phong)",
        kind=str, role="model", choices=SHADING_CHOICES, bench="", compiled=True)
    projection: Optional[str] = _option(
        None, "perspective or parallel; unset: the camera's own kind",
        kind=str, role="view", choices=PROJECTION_CHOICES, compiled=True)
    near: Optional[float] = _option(
        None, "near clip distance along the view axis; unset: from the scene's bounds",
        kind=float, role="view", unit="world units", minimum=0.0)
    far: Optional[float] = _option(
        None, "far clip distance along the view axis; unset: from the scene's bounds",
        kind=float, role="view", unit="world units", minimum=0.0)
    ambient: float = _option(
        0.2, "ambient intensity I_a of the course text's eq. 18",
        kind=float, role="view", minimum=("min", 0.0))
    cull: str = _option(
        "auto", "drop back faces: auto (of solid shapes with known ordering), back (every "
        "back face) or none", kind=str, role="view", choices=CULL_CHOICES, compiled=True)
    attenuation: bool = _option(
        False, "point and spot lights fall off as 1/d^2", kind=bool, role="view",
        compiled=True)
    headlight: bool = _option(
        True, "add a light along the view when the scene has none", kind=bool, role="view")
    texture_filter: str = _option(
        "mipmap", "texture filtering: nearest, bilinear or mipmap (trilinear)",
        kind=str, role="model", choices=TEXTURE_FILTER_CHOICES, bench="tex-", compiled=True)
    samples: int = _option(
        1, "antialiasing samples per pixel (supersampling, then a box filter)",
        kind=int, role="sampling", choices=SAMPLES_CHOICES, unit="samples per pixel",
        bench="aa-", compiled=True)
    interpolation: str = _option(
        "perspective", "attribute interpolation: perspective-correct, or affine in screen "
        "space (the course text's)", kind=str, role="quality", choices=INTERPOLATION_CHOICES,
        bench="", compiled=True)
    depth_format: str = _option(
        "reversed", "depth buffer: reversed (float32 near/w), zw (float32 z/w), int24, int16 "
        "or view_z (the course text's naive Z-buffer)", kind=str, role="quality",
        choices=DEPTH_FORMAT_CHOICES, bench="depth-", compiled=True)
    subpixel_bits: int = _option(
        8, "fixed-point precision of snapped vertices", kind=int, role="quality",
        choices=SUBPIXEL_BITS_CHOICES, unit="bits", bench="subpixel-", compiled=True)
    fast_math: bool = _option(
        False, "-cl-fast-relaxed-math and an approximate specular power",
        kind=bool, role="quality", bench="fast-math", compiled=True)
    generic: bool = _option(
        False, "one kernel that handles every scene feature at run time instead of one "
        "specialised to the scene (measures what specialisation saves)",
        kind=bool, role="quality", bench="generic-kernel")
    profile: bool = _option(
        False, "time each pipeline stage with OpenCL profiling events (frame.stats['ms']; "
        "clraster render prints the table); the image is the same",
        kind=bool, role="quality")

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, _checked(f, getattr(self, f.name)))
        if self.near is not None and self.far is not None and not self.near < self.far:
            raise RenderOptionError(f"near {self.near} / far {self.far}: need near < far")

    @classmethod
    def names(cls) -> Tuple[str, ...]:
        """The field names, in declaration order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], base: Optional["RenderOptions"] = None,
                     text: bool = False) -> "RenderOptions":
        """Options from a mapping of field names (unknown names are a RenderOptionError);
        ``base`` (default: the defaults) supplies the rest.  text: values may be text, as
        a CSV cell or a command line gives them, and are converted by each field's kind."""
        unknown = [k for k in values if k not in FIELDS]
        if unknown:
            raise RenderOptionError(f"unknown render option(s) {', '.join(map(_shown, unknown))}"
                                    "; use " + ", ".join(FIELDS))
        if text:
            values = {k: convert_text(k, v) for k, v in values.items()}
        return replace(base, **values) if base is not None else cls(**values)

    def with_(self, **overrides) -> "RenderOptions":
        """A copy with some fields changed (validated)."""
        return self.from_mapping(overrides, base=self)

    def as_dict(self) -> Dict[str, Any]:
        return asdict(self)

    def changed(self) -> Dict[str, Any]:
        """The fields that differ from their defaults."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if getattr(self, f.name) != f.default}

    @classmethod
    def describe(cls, name) -> str:
        """Help text of a field with its unit and default, for --help and docs."""
        f = FIELDS[name]
        meta = f.metadata
        text = meta["help"]
        if meta["unit"] and meta["kind"] is not int:
            text += f" ({meta['unit']})"
        if f.default is None:
            return text
        default = f.default
        if meta["kind"] is bool:
            default = "on" if default else "off"
        return f"{text} (default {default})"

    def of_roles(self, *roles) -> Dict[str, Any]:
        """{name: value} of the fields of the given roles (view, model, sampling,
        quality)."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.metadata["role"] in roles}


#: name -> dataclasses.Field of every option, in declaration order
FIELDS = {f.name: f for f in fields(RenderOptions)}


def _shown(value):
    """A value given by a user or a file, short and escaped, for a message."""
    return quote(value) if isinstance(value, str) else printable(repr(value), 60)


def _fail(name, value, need):
    raise RenderOptionError(f"{name} {_shown(value)}: {need}")


def _checked(f, value):
    """``value`` of field ``f`` in its canonical type, or a RenderOptionError that says what
    the field takes."""
    meta = f.metadata
    kind, choices, name = meta["kind"], meta["choices"], f.name
    if value is None:
        if f.default is None:
            return None
        _fail(name, value, f"give a value ({RenderOptions.describe(name)})")
    if kind is bool:
        if isinstance(value, bool) or (type(value).__name__ == "bool_"):
            return bool(value)
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        _fail(name, value, "give true or false")
    if kind is str:
        if not isinstance(value, str) or value not in choices:
            _fail(name, value, "use " + ", ".join(choices))
        return value
    number = _number(value)
    if number is None or not math.isfinite(number):
        _fail(name, value, "give a finite number" + (", one of " + ", ".join(
            map(str, choices)) if choices else ""))
    if kind is int:
        if number != int(number):
            _fail(name, value, "give a whole number, one of " + ", ".join(map(str, choices)))
        number = int(number)
    else:
        number = float(number)
    if choices is not None and number not in choices:
        _fail(name, value, "use one of " + ", ".join(map(str, choices)))
    minimum = meta["minimum"]
    if isinstance(minimum, tuple) and not number >= minimum[1]:
        _fail(name, value, f"need at least {minimum[1]:g}")
    if minimum is not None and not isinstance(minimum, tuple) and not number > minimum:
        _fail(name, value, f"need more than {minimum:g}")
    return number


def _number(value):
    """A real number as a Python float, or None (bools, text, lists are not numbers)."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return None
    try:
        if isinstance(value, numbers.Real):
            return float(value)
    except (OverflowError, TypeError, ValueError):
        pass
    return None


def convert_text(name, value):
    """``value`` for option ``name`` from text (a command line, a CSV cell, a JSON string);
    values that are not text pass through to the field's own check."""
    if name not in FIELDS:
        raise RenderOptionError(f"unknown render option {_shown(name)}; use "
                                + ", ".join(FIELDS))
    if not isinstance(value, str):
        return value
    kind = FIELDS[name].metadata["kind"]
    text = value.strip()
    if kind is bool:
        low = text.lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off", ""):
            return False
        _fail(name, value, "give true or false")
    if kind in (int, float):
        try:
            return float(text) if kind is float else _int_text(text)
        except (ValueError, OverflowError):
            _fail(name, value, "give a number" + (", one of " + ", ".join(
                map(str, FIELDS[name].metadata["choices"]))
                if FIELDS[name].metadata["choices"] else ""))
    return text


def _int_text(text):
    try:
        return int(text)
    except ValueError:
        return float(text)          # "4.0": the field's check takes whole numbers


def bench_settings():
    """{row name: {field: value}} of ``clraster bench``: each bench field's other choices
    (bool fields: switched on), after the default row."""
    out = {"default": {}}
    for f in fields(RenderOptions):
        prefix = f.metadata["bench"]
        if prefix is None:
            continue
        if f.metadata["kind"] is bool:
            out[prefix] = {f.name: not f.default}
            continue
        for choice in f.metadata["choices"]:
            if choice != f.default:
                out[f"{prefix}{str(choice).replace('_', '')}"] = {f.name: choice}
    return out
