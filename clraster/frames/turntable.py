"""A turntable: frames of one scene from cameras circling its centre.

The scene is uploaded and the kernels are built for the first frame; every later frame only
sends new camera uniforms.  Files are encoded and written on a second thread while the next
frame renders (zlib and file writes release the GIL)."""
import re
import time
from concurrent.futures import ThreadPoolExecutor

from ..errors import RenderOptionError
from ..images.output import frame_files, write_files
from ..scene.cameras import orbit


#: a printf conversion: '%%' (a literal percent sign) or one field, e.g. '%04d'
_PRINTF_FIELD = re.compile(r"%(%|[-+ #0]*[0-9]*(?:\.[0-9]*)?[a-zA-Z]?)")
#: the one field a frame pattern may hold: a whole number, at most 99 characters wide
_FRAME_FIELD = re.compile(r"[-+ #0]*[0-9]{0,2}[diu]")


def frame_path(pattern, index):
    """``pattern`` with its printf field filled: 'frames/f_%04d.png' % 7 -> f_0007.png."""
    fields = [f for f in _PRINTF_FIELD.findall(pattern) if f != "%"]
    if len(fields) != 1 or not _FRAME_FIELD.fullmatch(fields[0]):
        raise RenderOptionError(f"output {pattern!r}: name the frames with one printf "
                                "field for the frame number, e.g. 'frames/frame_%04d.png'")
    return pattern % index


def _save(frame, path, depth_path, ascii):
    """Encode and write one frame's files (on the writer thread: render returns new arrays
    each frame, so nothing is shared with the next render)."""
    write_files(frame_files(frame, path, depth_path, ascii=ascii))


def render_turntable(renderer, scene, pattern, frames=120, width=640, height=480,
                     elevation_deg=None, degrees=360.0, camera=None, up=None,
                     options=None, depth_pattern=None, ascii=False, progress=None):
    """Render ``frames`` views orbiting ``scene`` to files named by ``pattern`` (and
    ``depth_pattern``, optional).  Returns {"frames", "seconds", "fps", "uploads", "builds",
    "uploads_after_first", "builds_after_first", "ms"}: scene uploads and kernel builds of
    the renderer during the run, and during the frames after the first (0 when only the
    camera changed); ms: each frame's stats["ms"] with the profile option, else empty."""
    frame_path(pattern, 0)
    if depth_pattern is not None:
        frame_path(depth_pattern, 0)
    cams = orbit(scene, frames, elevation_deg, camera, up, width / height, degrees)
    uploads0, builds0 = renderer.uploads, renderer.programs.builds
    start = time.perf_counter()
    pending, profiles = [], []
    with ThreadPoolExecutor(max_workers=1) as writer:
        for i, cam in enumerate(cams):
            frame = renderer.render(scene, width, height, camera=cam, **(options or {}))
            if "ms" in frame.stats:
                profiles.append(frame.stats["ms"])
            pending.append(writer.submit(
                _save, frame, frame_path(pattern, i),
                frame_path(depth_pattern, i) if depth_pattern else None, ascii))
            while len(pending) > 2:           # at most two frames waiting to be written
                pending.pop(0).result()
            if i == 0:
                after_first = (renderer.uploads, renderer.programs.builds)
            if progress is not None:
                progress.update()
        for fut in pending:
            fut.result()
    seconds = time.perf_counter() - start
    return {"frames": len(cams), "seconds": seconds, "fps": len(cams) / seconds,
            "uploads": renderer.uploads - uploads0,
            "builds": renderer.programs.builds - builds0,
            "uploads_after_first": renderer.uploads - after_first[0],
            "builds_after_first": renderer.programs.builds - after_first[1],
            "ms": profiles}
