"""clraster: a GPU-style tile rasterizer in OpenCL kernels, driven from Python.

    scene = clraster.load("scenes/course_sample.wrl")
    frame = clraster.Renderer().render(scene, width=640, height=480, shading="phong")
    clraster.write_ppm("out.ppm", frame.color)
"""
from .device import DeviceInfo, devices
from .errors import (CapacityError, ClrasterError, DeviceError, ImageFormatError,
                     KernelBuildError, LayoutMismatchError, ParseError, RenderOptionError,
                     SceneError)
from .ppm import read_ppm, write_ppm
from .renderer import Frame, Renderer
from .scene.model import (DirectionalLight, Material, OrthographicCamera, PerspectiveCamera,
                          PointLight, Scene)
from .scene.vrml import load

__version__ = "0.1.0"

__all__ = ["load", "devices", "DeviceInfo", "Renderer", "Frame", "Scene", "Material",
           "DirectionalLight", "PointLight", "PerspectiveCamera", "OrthographicCamera",
           "write_ppm", "read_ppm", "ClrasterError", "DeviceError", "KernelBuildError",
           "LayoutMismatchError", "CapacityError", "SceneError", "ParseError",
           "RenderOptionError",
           "ImageFormatError"]
