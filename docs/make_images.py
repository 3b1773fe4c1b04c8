"""Regenerate the README's gallery with clraster's own command line:

    python docs/make_images.py

Each picture is made by the command listed beside it in the README (the same list as
GALLERY below).  The real-world worlds come from ../shared/vrml1 (Castle Game Engine's demo
models, GPL >= 2 by their authors); those pictures are skipped when that folder is absent."""
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

GALLERY = [
    "clraster render scenes/course_sample.wrl -o docs/course_sample.png --size 320x240",
    "clraster render scenes/shaded_sphere.wrl -o docs/sphere_flat.png --size 240x180 "
    "--shading flat",
    "clraster render scenes/shaded_sphere.wrl -o docs/sphere_gouraud.png --size 240x180 "
    "--shading gouraud",
    "clraster render scenes/shaded_sphere.wrl -o docs/sphere_phong.png --size 240x180",
    "clraster render scenes/primitives_and_lights.wrl -o docs/primitives_and_lights.png "
    "--size 480x300",
    "clraster render ../shared/vrml1/castle/old/vrml_1/castle_with_lights_and_camera.wrl "
    "-o docs/castle.png --size 480x300 --samples 4",
    "clraster render ../shared/vrml1/vrml_1/kings_head.wrl -o docs/kings_head.png "
    "--size 320x240 --camera-position 3,1,5 --fit --samples 4",
    "clraster render ../shared/vrml1/text/vrml_1/text.wrl -o docs/text.png --size 480x360 --fit",
    "clraster render ../shared/vrml1/vrml_1/points.wrl -o docs/points.png --size 160x120",
    "clraster render ../shared/vrml1/lights_materials/vrml_1/normals.wrl "
    "-o docs/normals_lines.png --size 320x240",
    "clraster render ../shared/vrml1/vrml_1/kings_head_transparent.wrl "
    "-o docs/kings_head_transparent.png --size 320x240 --camera-position 3,1,5 --fit "
    "--samples 4",
]


def main():
    for command in GALLERY:
        args = shlex.split(command)
        if any(a.startswith("../shared/") and not (ROOT / a).exists() for a in args):
            print("skipped (no ../shared/vrml1):", command)
            continue
        print(command)
        subprocess.run([sys.executable, "-m", "clraster", *args[1:]], cwd=ROOT, check=True)


if __name__ == "__main__":
    main()
