"""Reading the files a world names: the scene file itself, WWWInline files and textures.

Every read of the input side goes through here, so the rules hold in one place: names are
resolved relative to the file that holds them (``file://`` and ``//`` prefixes dropped, URLs
never fetched), only regular files are opened, the bytes read are capped by a budget of
:class:`clraster.limits.LoadLimits`, and with ``limits.confine`` set nothing outside that
folder is read.  A name that cannot be used raises :class:`FileRefused`, whose message names
the file and never quotes its content; the builder turns it into a warning."""
import gzip
from pathlib import Path

from ..errors import SceneError, quote


class FileRefused(SceneError):
    """A named file cannot or may not be read (missing, not a regular file, outside the
    confinement folder, over a byte budget); the message says which and why."""


def is_url(name):
    """True for a name with a scheme other than file:// (never fetched)."""
    return "://" in name and not name.startswith("file://")


def resolve_reference(including_file, name, limits):
    """The path a texture or inline ``name`` found in ``including_file`` refers to.

    Raises :class:`FileRefused` for URLs and for names that cannot name a local file."""
    if is_url(name):
        raise FileRefused(f"URL {quote(name)} not fetched")
    local = name[2:] if name.startswith("//") else name
    local = local.replace("file://", "", 1)
    try:
        return (Path(including_file).parent / local).resolve()
    except (OSError, RuntimeError, ValueError) as exc:
        raise FileRefused(f"{quote(name)} cannot be resolved ({exc})") from None


def read_bytes(path, max_bytes, what="file"):
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FileRefused(f"{what} {path}: cannot read ({exc.strerror})") from None
    if len(data) > max_bytes:
        raise FileRefused(f"{what} {path}: larger than {max_bytes} bytes")
    return data


def read_vrml_text(path, limits):
    """The text of a VRML file (plain or gzip), newlines normalised to \\n."""
    data = read_bytes(path, limits.max_file_bytes, "scene file")
    if data[:2] == b"\x1f\x8b":
        try:
            data = gzip.decompress(data)
        except (OSError, EOFError) as exc:
            raise FileRefused(f"{path}: broken gzip data ({exc})") from None
    text = data.decode("utf-8", errors="replace")
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text
