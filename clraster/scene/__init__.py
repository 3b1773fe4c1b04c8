"""The scene model (numpy arrays, no OpenCL) and the loaders that build it."""
from .cameras import OrthographicCamera, PerspectiveCamera
from .model import DirectionalLight, Material, PointLight, Scene, SpotLight, Texture

__all__ = ["Scene", "Material", "DirectionalLight", "PointLight", "PerspectiveCamera",
           "OrthographicCamera", "SpotLight", "Texture"]
