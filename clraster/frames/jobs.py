"""Render jobs: one scene, one view, one set of options and where the files go.

A :class:`Job` is plain, picklable data (a scene file path or a :class:`Scene`'s arrays, a
:class:`CameraSpec`, render options), so the same job runs in this process, in a
``concurrent.futures`` pool or on a Dask worker and gives the same bytes.  Jobs come from
Python, from a JSON or CSV file (:func:`load_jobs`), or from a list of scene files."""
import csv
import json
import numbers
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import RenderOptionError, printable, quote
from ..options import RenderOptions, convert_text
from ..values import convert, parse_bool, parse_size
from ..scene.cameras import OrthographicCamera, PerspectiveCamera
from .camera_spec import CameraSpec

#: the render options a job may set: every RenderOptions field
RENDER_OPTIONS = RenderOptions.names()
#: camera keys of a job file, and the CameraSpec field each sets
CAMERA_KEYS = {"camera_position": "position", "position": "position", "look_at": "look_at",
               "up": "up", "fov": "fov_deg", "view_height": "view_height", "fit": "fit"}
JOB_KEYS = ("scene", "output", "name", "size", "width", "height", "depth_out", "id_out",
            "ascii", "camera")


@dataclass
class Job:
    """One image to render.

    scene: a VRML file path or a :class:`clraster.Scene`.  output: the image path (format by
    extension; None: the arrays come back in the result).  depth_out, id_out: optional
    depth map (.pgm/.npy) and triangle-id (.npy) paths.  camera: a :class:`CameraSpec`, a
    camera object, or None for the scene's camera.  options: keyword arguments of
    :meth:`Renderer.render` (shading, samples, ...).  name: a label for reports."""
    scene: object
    output: str = None
    width: int = 640
    height: int = 480
    camera: object = None
    options: dict = field(default_factory=dict)
    depth_out: str = None
    id_out: str = None
    ascii: bool = False
    name: str = None

    def __post_init__(self):
        if isinstance(self.options, RenderOptions):
            self.options = self.options.as_dict()
        if not isinstance(self.options, dict):
            raise RenderOptionError("job options: give a dict of render options or a "
                                    "RenderOptions")
        unknown = [k for k in self.options if k not in RENDER_OPTIONS]
        if unknown:         # values are checked when the job runs (or by from_dict)
            raise RenderOptionError(f"unknown render option(s) {', '.join(map(_shown, unknown))}"
                                    "; use " + ", ".join(RENDER_OPTIONS))
        for key in ("output", "depth_out", "id_out"):
            value = getattr(self, key)
            if value is not None and not isinstance(value, (str, os.PathLike)):
                raise RenderOptionError(f"{key} {_shown(value)}: give a file path")
        if self.name is not None and not isinstance(self.name, str):
            raise RenderOptionError(f"name {_shown(self.name)}: give a text label")
        for key in ("width", "height"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                raise RenderOptionError(f"{key} {_shown(value)}: give a whole number of "
                                        "pixels, at least 1")
            setattr(self, key, int(value))
        self.ascii = parse_bool(self.ascii)
        if self.name is None:
            self.name = (Path(self.scene).name if isinstance(self.scene, (str, os.PathLike))
                         else getattr(self.scene, "name", "") or "scene")

    def resolve_camera(self, scene):
        if isinstance(self.camera, CameraSpec):
            return self.camera.resolve(scene, self.width / self.height)
        if self.camera is None or isinstance(self.camera, (PerspectiveCamera,
                                                           OrthographicCamera)):
            return self.camera
        raise RenderOptionError(f"job camera {self.camera!r}: give a CameraSpec, a camera "
                                "object or None")

    @classmethod
    def from_dict(cls, entry, defaults=None, base_dir=None, out_dir=None):
        """A job from a JSON object or CSV row.  ``defaults`` fill unset keys; relative scene
        paths are taken from ``base_dir``, relative output paths from ``out_dir``."""
        given = {k: v for k, v in entry.items() if v is not None and v != ""}
        defaults = dict(defaults or {})
        if given.keys() & {"size", "width", "height"}:    # the job's own size wins whole
            for key in ("size", "width", "height"):
                defaults.pop(key, None)
        merged = {**{k: v for k, v in defaults.items() if v is not None and v != ""}, **given}
        camera = merged.pop("camera", None) or {}
        if not isinstance(camera, dict):
            raise RenderOptionError("camera: give an object of position, look_at, up, fov, "
                                    "view_height, fit")
        spec, options, job = {}, {}, {}
        for key, value in list(merged.items()) + [(k, v) for k, v in camera.items()]:
            if key in CAMERA_KEYS:
                spec[CAMERA_KEYS[key]] = value
            elif key in RENDER_OPTIONS:
                options[key] = convert_text(key, value)
            elif key in JOB_KEYS:
                job[key] = value
            else:
                raise RenderOptionError(
                    f"unknown job key {_shown(key)}; use " + ", ".join(
                        JOB_KEYS + tuple(CAMERA_KEYS) + tuple(RENDER_OPTIONS)))
        if "scene" not in job:
            raise RenderOptionError("a job needs a 'scene' (a VRML file path)")
        width, height = (parse_size(job.pop("size")) if "size" in job
                         else (convert("width", int, job.pop("width", 640)),
                               convert("height", int, job.pop("height", 480))))
        job.pop("width", None), job.pop("height", None)
        scene = job.pop("scene")
        if not isinstance(scene, str) or not scene:
            raise RenderOptionError(f"scene {_shown(scene)}: give a VRML file path")
        scene = Path(scene).expanduser()
        if base_dir is not None and not scene.is_absolute():
            scene = Path(base_dir) / scene
        for key in ("output", "depth_out", "id_out", "name"):
            if key in job and not isinstance(job[key], str):
                raise RenderOptionError(f"{key} {_shown(job[key])}: give "
                                        + ("a text label" if key == "name" else "a file path"))
        for key in ("output", "depth_out", "id_out"):
            if key in job and out_dir is not None and not Path(job[key]).is_absolute():
                job[key] = str(Path(out_dir) / job[key])
        if "ascii" in job:
            job["ascii"] = parse_bool(job["ascii"])
        # every value is checked here, so that a bad one fails this job before any renders
        checked = RenderOptions.from_mapping(options)
        options = {k: getattr(checked, k) for k in options}
        return cls(scene=str(scene), width=width, height=height,
                   camera=CameraSpec(**spec) if spec else None, options=options, **job)


def _shown(value):
    """A value from a job file, short and escaped, for a message."""
    return quote(value) if isinstance(value, str) else printable(repr(value), 60)


def load_jobs(path, defaults=None, out_dir=None):
    """[Job or error message] from a JSON file (a list of objects, or {"defaults": {...},
    "jobs": [...]}) or a CSV file (a header row of job keys).  Scene paths are relative to
    the file's folder; an entry that is not a valid job becomes its error message, so the
    others still run."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise RenderOptionError(f"{path}: cannot read the job file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise RenderOptionError(f"{path}: not UTF-8 text (byte {exc.start}); save the job "
                                "file as UTF-8") from None
    text = text.lstrip("\ufeff")           # spreadsheet exports often start with a BOM
    if path.suffix.lower() == ".csv":
        try:
            entries = [dict(row) for row in csv.DictReader(text.splitlines(), strict=True)]
        except csv.Error as exc:
            raise RenderOptionError(f"{path}: not a CSV job file ({exc})") from None
        file_defaults = {}
    elif path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise RenderOptionError(f"{path}:{exc.lineno}:{exc.colno}: {exc.msg}") from None
        except (ValueError, RecursionError) as exc:     # e.g. an integer of 5000 digits
            raise RenderOptionError(f"{path}: a value cannot be read "
                                    f"({printable(exc, 120)})") from None
        if isinstance(data, dict):
            file_defaults, entries = data.get("defaults", {}), data.get("jobs")
        else:
            file_defaults, entries = {}, data
        if not isinstance(entries, list):
            raise RenderOptionError(f"{path}: give a list of jobs, or an object with 'jobs'")
        if not isinstance(file_defaults, dict):
            raise RenderOptionError(f"{path}: 'defaults' is an object of job keys")
    else:
        raise RenderOptionError(f"{path}: job files are .json or .csv")
    merged_defaults = {**(defaults or {}), **file_defaults}
    jobs = []
    for i, entry in enumerate(entries):
        try:
            if not isinstance(entry, dict):
                raise RenderOptionError("a job is an object of keys (scene, output, ...)")
            jobs.append(Job.from_dict(entry, merged_defaults, path.parent, out_dir))
        except RenderOptionError as exc:
            jobs.append(f"{path}: {exc}")
    return jobs


def refuse_shared_outputs(jobs):
    """A job writing a file that an earlier job writes becomes an error message (one
    image would silently overwrite the other)."""
    owner, out = {}, []
    for i, job in enumerate(jobs):
        if isinstance(job, Job):
            for path in (job.output, job.depth_out, job.id_out):
                if path is None:
                    continue
                key = os.path.abspath(path)
                if key in owner:
                    job = (f"{job.name}: {path} is also written by job {owner[key] + 1}; "
                           "give each job its own output")
                    break
                owner[key] = i
        out.append(job)
    return out


def name_outputs(jobs, out_dir, extension=".png"):
    """Give every job without an output ``out_dir/<scene stem><extension>``; names that
    would collide get _2, _3, ... so no job overwrites another's image."""
    taken = {os.path.abspath(j.output) for j in jobs if isinstance(j, Job) and j.output}
    out = []
    for job in jobs:
        if isinstance(job, Job) and job.output is None:
            stem = Path(job.name).stem or "scene"
            candidate, k = Path(out_dir) / f"{stem}{extension}", 1
            while os.path.abspath(candidate) in taken:
                k += 1
                candidate = Path(out_dir) / f"{stem}_{k}{extension}"
            taken.add(os.path.abspath(candidate))
            job = replace(job, output=str(candidate))
        out.append(job)
    return out
