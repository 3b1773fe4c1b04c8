"""The README's examples stay true: every command line parses, the JSON job file loads, and
the gallery commands are the ones docs/make_images.py runs."""
import json
import re
import shlex
import sys

import pytest

import clraster
from clraster.cli import build_parser
from conftest import ROOT

README = (ROOT / "README.md").read_text()


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, re.S)


def _commands():
    cmds = []
    for block in _blocks("sh"):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("  #")[0].strip().rstrip("&").strip()
            if line.startswith("clraster "):
                cmds.append(line)
    return cmds


@pytest.mark.parametrize("command", _commands())
def test_readme_command_parses(command):
    args = build_parser().parse_args(shlex.split(command)[1:])
    assert hasattr(args, "run")


def test_readme_json_job_file_loads(tmp_path):
    (block,) = [b for b in _blocks("json") if '"jobs"' in b]
    path = tmp_path / "views.json"
    path.write_text(block)
    json.loads(block)
    jobs = clraster.load_jobs(path, out_dir=tmp_path)
    assert all(isinstance(j, clraster.Job) for j in jobs), jobs
    assert jobs[1].options == {"samples": 4, "shading": "phong"}
    assert jobs[1].camera.view_height == 300 and jobs[0].camera.fit


def test_gallery_commands_are_in_the_readme():
    sys.path.insert(0, str(ROOT / "docs"))
    try:
        import make_images
    finally:
        sys.path.pop(0)
    for command in make_images.GALLERY:
        if "--shading gouraud" in command or command.endswith("--size 240x180"):
            continue                       # the README names these two by their flag
        assert f"`{command}`" in README, command
