"""Budgets for reading untrusted input: one home for every limit the loader enforces.

A VRML file is small text that can ask for a lot: DEF/USE and inlines multiply geometry,
an SFImage or a texture file declares its own size, a gzip stream inflates a thousandfold.
Every size read from a file is checked against what is really there and against these
budgets before anything is allocated.  A budget that is hit on the whole scene (triangles,
the scene file itself) is a :class:`clraster.BudgetError`; one hit by a single texture or
inline is a warning, and the rest of the world is drawn.

Change them per load (``clraster.load(path, max_triangles=...)``, ``limits=LoadLimits(...)``)
or on the command line (``--max-triangles``, ``--confine``)."""
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Optional

from .errors import RenderOptionError, printable


@dataclass(frozen=True)
class LoadLimits:
    #: triangles a scene may expand to, counted while building (DEF/USE and inlines
    #: included; each segment of an IndexedLineSet and point of a PointSet counts as
    #: one), before the arrays that would hold them are made.  A load peaks at about
    #: 350-550 bytes a triangle (measured on meshes and on instanced primitives), so the
    #: default keeps a file of a few bytes from asking for more than ~5 GB; bigger worlds
    #: raise it (--max-triangles, max_triangles=)
    max_triangles: int = 10_000_000
    #: nodes a scene's traversal may visit, counted like triangles on the expanded tree: it
    #: bounds the work of files that repeat nodes without geometry (2**40 Translations); a
    #: visit costs 1-2 us, so the default keeps the walk within seconds (a 4 MB exporter file
    #: of 6,000 shapes is 24,000 visits)
    max_nodes: int = 4_000_000
    #: bytes of VRML text read from one file, after decompression (scene file or inline);
    #: far above the text of real worlds; parsing holds several times the text in memory
    max_file_bytes: int = 256 << 20
    #: bytes of VRML text read in one load, the scene file and all its inlines together
    #: (after decompression): bounds the time many inflating inlines can take
    max_total_bytes: int = 512 << 20
    #: bytes read from one texture file before it is decoded
    max_texture_file_bytes: int = 256 << 20
    #: decoded pixels of one texture (width x height); past it the texture is skipped
    max_texture_pixels: int = 64 << 20
    #: decoded pixels of all a scene's textures together: each texture is checked against
    #: what is left of it from its header, before it is decoded (4 bytes a pixel)
    max_total_texture_pixels: int = 256 << 20
    #: texture edge on the device: larger textures are downscaled, with a warning
    max_texture_edge_px: int = 8192
    #: inline files read while loading one scene (each file once, however often it is used)
    max_inline_files: int = 10_000
    #: lights a scene keeps (every light is summed at every pixel it reaches); later ones
    #: are dropped with a warning, and the rest of the world is drawn
    max_lights: int = 256
    #: characters of AsciiText a scene lays out, counted over every use of every node
    #: (DEF/USE repeats count again); those past it are not drawn, with a warning.  A glyph
    #: is about 40 triangles (180 at most): the default is some 4M triangles, a load of
    #: about 2.5 s
    max_text_characters: int = 100_000
    #: textures and inlines must lie inside this existing folder, their real paths (symlinks
    #: resolved) checked on the opened file (None: anywhere); the scene file itself is read
    #: wherever it lies, since the user named it
    confine: Optional[Path] = None

    def __post_init__(self):
        for name in ("max_triangles", "max_nodes", "max_file_bytes", "max_total_bytes",
                     "max_texture_file_bytes", "max_texture_pixels", "max_texture_edge_px",
                     "max_inline_files", "max_lights", "max_total_texture_pixels",
                     "max_text_characters"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise RenderOptionError(f"{name} {value!r}: give a positive whole number")
        if self.confine is not None:
            object.__setattr__(self, "confine", _confine_folder(self.confine))

    def with_overrides(self, **overrides):
        """A copy with the given fields replaced; None values leave a field as it is."""
        return replace(self, **{k: v for k, v in overrides.items() if v is not None})


def _confine_folder(folder):
    """The real path of the confinement folder, which must exist (a folder that does not
    would refuse every texture and inline, which is never what was meant)."""
    try:
        real = Path(os.fsdecode(folder)).expanduser().resolve()
        ok = real.is_dir()
    except (OSError, RuntimeError, TypeError, ValueError):
        ok = False
    if not ok:
        raise RenderOptionError(f"confine {printable(repr(folder), 200)}: give an existing "
                                "folder")
    return real


DEFAULT_LIMITS = LoadLimits()
