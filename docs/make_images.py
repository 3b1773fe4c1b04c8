"""Regenerate the README's pictures with clraster itself: python docs/make_images.py"""
import struct
import sys
import zlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import clraster  # noqa: E402
from clraster.scene import primitives  # noqa: E402


def write_png(path, img):
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))
    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                           + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def main():
    r = clraster.Renderer()
    s = primitives.sphere_scene(1200)
    s.cameras = [clraster.PerspectiveCamera(position=(0.4, 0.6, 3.0)).look_at((0, 0, 0))]
    s.lights = [clraster.DirectionalLight(direction=(-0.4, -0.5, -1.0)),
                clraster.PointLight(location=(1.5, 1.2, 1.5), color=(0.3, 0.4, 0.9))]
    row = [r.render(s, 240, 180, shading=m).color for m in ("flat", "gouraud", "phong")]
    write_png(ROOT / "docs" / "shading.png", np.concatenate(row, axis=1))
    sample = clraster.load(ROOT / "scenes" / "course_sample.wrl")
    write_png(ROOT / "docs" / "course_sample.png", r.render(sample, 320, 240).color)
    world = clraster.load(ROOT / "scenes" / "primitives_and_lights.wrl")
    write_png(ROOT / "docs" / "primitives_and_lights.png", r.render(world, 480, 300).color)


if __name__ == "__main__":
    main()
