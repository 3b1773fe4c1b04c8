"""OpenCL platform and device selection."""
from dataclasses import dataclass

from .errors import DeviceError

_INSTALL_HINT = ("install an OpenCL driver; the simplest is PoCL's CPU device: "
                 "pip install 'clraster[pocl]' (pocl-binary-distribution)")


@dataclass(frozen=True)
class DeviceInfo:
    index: str        # "platform:device", as in PYOPENCL_CTX
    platform: str
    device: str
    type: str         # CPU, GPU, ACCELERATOR, ...

    def __str__(self):
        return f"{self.index}  {self.type:<5} {self.device}  [{self.platform}]"


def _platforms():
    import pyopencl as cl
    try:
        return cl.get_platforms()
    except cl.Error as exc:
        raise DeviceError(f"no OpenCL platform found ({exc}); {_INSTALL_HINT}") from None


def _type_name(bits):
    import pyopencl as cl
    for flag, name in ((cl.device_type.GPU, "GPU"), (cl.device_type.CPU, "CPU"),
                       (cl.device_type.ACCELERATOR, "ACCELERATOR")):
        if bits & flag:
            return name
    return "OTHER"


def _device_list():
    import pyopencl as cl
    found = []
    for p_i, plat in enumerate(_platforms()):
        try:
            devs = plat.get_devices()
        except cl.Error:
            continue
        for d_i, dev in enumerate(devs):
            found.append((DeviceInfo(f"{p_i}:{d_i}", plat.name.strip(), dev.name.strip(),
                                     _type_name(dev.type)), dev))
    return found


def devices():
    """List what OpenCL offers: a list of :class:`DeviceInfo` (index, platform, device, type)."""
    return [info for info, _ in _device_list()]


def select_device(spec=None):
    """Pick a ``pyopencl.Device``.

    spec None: PoCL's CPU device when present, else the first device;
    "P:D" (or "P"): indices as in PYOPENCL_CTX; anything else: a case-insensitive substring of
    the device or platform name."""
    found = _device_list()
    if not found:
        raise DeviceError(f"no OpenCL device found; {_INSTALL_HINT}")
    if spec is None or spec == "":
        for info, dev in found:
            if "portable computing language" in info.platform.lower() and info.type == "CPU":
                return dev
        return found[0][1]
    spec = str(spec)
    parts = spec.split(":")
    if all(p.isdigit() for p in parts) and len(parts) <= 2:
        index = spec if len(parts) == 2 else f"{parts[0]}:0"
        for info, dev in found:
            if info.index == index:
                return dev
        raise DeviceError(f"no OpenCL device {index!r}; available: "
                          + ", ".join(i.index for i, _ in found) + " (see `clraster devices`)")
    for info, dev in found:
        if spec.lower() in info.device.lower() or spec.lower() in info.platform.lower():
            return dev
    raise DeviceError(f"no OpenCL device matches {spec!r}; available: "
                      + "; ".join(f"{i.index} {i.device}" for i, _ in found)
                      + " (see `clraster devices`)")
