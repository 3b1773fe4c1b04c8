"""clraster: a GPU-style tile rasterizer in OpenCL kernels, driven from Python.

    scene = clraster.load("scenes/course_sample.wrl")
    camera = clraster.PerspectiveCamera(position=(4, 3, 8)).look_at(scene.origin).fit(scene)
    frame = clraster.Renderer().render(scene, width=640, height=480, camera=camera)
    frame = clraster.Renderer().render(scene, 640, 480, options=clraster.RenderOptions(samples=4))
    frame.save("out.png")                   # or write_ppm("out.ppm", frame.color)

    results = clraster.render_many([clraster.Job("a.wrl", "a.png"), ...], executor=None)
"""
from .device import DeviceInfo, devices
from .errors import (BudgetError, CapacityError, ClrasterError, DeviceError, ImageFormatError,
                     KernelBuildError, LayoutMismatchError, ParseError, RenderOptionError,
                     SceneError)
from .frames.jobs import Job, load_jobs
from .limits import LoadLimits
from .options import RenderOptions
from .images.output import write_image
from .images.ppm import read_pgm, read_ppm, write_ppm
from .renderer import Frame, Renderer
from .scene.cameras import OrthographicCamera, PerspectiveCamera, orbit
from .scene.model import DirectionalLight, Material, PointLight, Scene, SpotLight
from .scene.vrml import load
from .frames.camera_spec import CameraSpec
from .frames.workers import JobResult, render_many

__version__ = "0.1.0"

__all__ = ["load", "devices", "DeviceInfo", "Renderer", "Frame", "Scene", "Material",
           "DirectionalLight", "PointLight", "SpotLight", "PerspectiveCamera",
           "OrthographicCamera", "CameraSpec", "orbit", "Job", "JobResult", "load_jobs",
           "render_many", "write_image", "write_ppm", "read_ppm", "read_pgm", "ClrasterError", "DeviceError", "KernelBuildError",
           "LayoutMismatchError", "CapacityError", "BudgetError", "LoadLimits", "SceneError", "ParseError",
           "RenderOptionError", "RenderOptions",
           "ImageFormatError"]
