"""RenderOptions: one home for every render setting, and everything generated from it."""
import dataclasses
import json
import re
import subprocess
import sys

import numpy as np
import pytest

import clraster
from clraster import bench
from clraster.frames import jobs
from clraster.cli import options as cli_options
from clraster.options import FIELDS, RenderOptions, bench_settings
from clraster.pipeline import program, variants
from clraster.pipeline.bin import BinStage
from clraster.pipeline.fragments import FragmentStage
from clraster.pipeline.raster import RasterStage
from clraster.pipeline.resolve import ResolveStage
from clraster.pipeline.scan import ScanStage
from clraster.pipeline.setup import SetupStage
from clraster.pipeline.shade import ShadeStage
from clraster.pipeline.transform import TransformStage

from conftest import ROOT, SCENES, cli

NAMES = ("shading", "projection", "near", "far", "ambient", "cull", "attenuation",
         "headlight", "texture_filter", "samples", "interpolation", "depth_format",
         "subpixel_bits", "fast_math", "generic", "profile")
STAGES = (TransformStage, SetupStage, BinStage, RasterStage, FragmentStage, ShadeStage,
          ResolveStage, ScanStage)


def test_every_setting_is_a_field_with_help_and_default():
    assert set(RenderOptions.names()) == set(NAMES)
    for f in dataclasses.fields(RenderOptions):
        meta = f.metadata
        assert meta["help"] and meta["kind"] in (str, int, float, bool), f.name
        assert meta["role"] in ("view", "model", "sampling", "quality"), f.name
        if meta["choices"] is not None and f.default is not None:
            assert f.default in meta["choices"], f.name
    with pytest.raises(dataclasses.FrozenInstanceError):
        RenderOptions().shading = "flat"
    assert clraster.RenderOptions is RenderOptions


def test_cli_help_job_keys_and_bench_settings_agree_with_the_fields():
    flags = {dest: settings for _, dest, settings in
             cli_options.RENDER_FLAGS + cli_options.QUALITY_FLAGS}
    assert set(flags) == set(FIELDS)
    for name, settings in flags.items():
        f = FIELDS[name]
        assert settings["default"] == f.default, name
        assert settings.get("choices", f.metadata["choices"]) == f.metadata["choices"], name
        if f.default is not None:
            assert "default" in settings["help"], name
    r = cli("render", "--help")
    assert r.returncode == 0
    help_text = re.sub(r"\s+", " ", r.stdout)
    for name in FIELDS:
        flag = "--" + name.replace("_", "-")
        assert flag in help_text, flag
    for flag in ("--shading", "--cull", "--texture-filter"):
        assert re.search(re.escape(flag) + r" \{[^}]*\} [^-]*\(default \w+\)", help_text), flag
    assert set(jobs.RENDER_OPTIONS) == set(FIELDS)
    settings = dict(bench.SETTINGS, **bench.TEXTURE_SETTINGS)
    assert settings == bench_settings()
    for name, values in settings.items():
        assert set(values) <= set(FIELDS), name
        RenderOptions(**values)
    benched = {k for values in settings.values() for k in values}
    assert benched == {f.name for f in dataclasses.fields(RenderOptions)
                       if f.metadata["bench"] is not None}
    assert {"default", "depth-zw", "depth-viewz", "aa-16", "generic-kernel",
            "tex-nearest"} <= set(settings)


def test_option_names_are_listed_in_one_module_only():
    """Outside clraster/options.py no module spells out the list of setting names: no line
    names four of them, and no module defines more than three (as fields or keys
    at the start of a line)."""
    names = "|".join(NAMES)
    for path in (ROOT / "clraster").rglob("*.py"):
        if path.relative_to(ROOT).as_posix() == "clraster/options.py":
            continue
        defined = set()
        for line_no, line in enumerate(path.read_text().splitlines(), 1):
            found = set(re.findall(r"\b(" + names + r")\b", line))
            assert len(found) < 4, f"{path}:{line_no} lists options {sorted(found)}"
            m = re.match(r'\s*"?(' + names + r')"?\s*[:=]', line)
            if m and not re.match(r"\s*(" + names + r")\s*=[^=]", line):
                defined.add(m.group(1))       # a field or a key (not an assignment)
        assert len(defined) <= 3, f"{path} defines options {sorted(defined)}"


@pytest.mark.parametrize("bad, fragment", [
    (dict(ambient=float("nan")), "ambient nan: give a finite number"),
    (dict(ambient=-0.1), "ambient -0.1: need at least 0"),
    (dict(near=float("inf")), "near inf"),
    (dict(near=0.0), "need more than 0"),
    (dict(far=-3), "far -3"),
    (dict(near=2, far=1), "need near < far"),
    (dict(samples=1e400), "samples inf: give a finite number"),
    (dict(samples=3), "use one of 1, 4, 16"),
    (dict(samples=4.5), "whole number"),
    (dict(shading="toon"), "use flat, gouraud, phong"),
    (dict(shading=["phong"]), "use flat, gouraud, phong"),
    (dict(subpixel_bits=6), "use one of 4, 8"),
    (dict(fast_math="yes"), "give true or false"),
    (dict(depth_format=None), "give a value"),
    (dict(projection="fisheye"), "use perspective, parallel"),
])
def test_bad_values_are_render_option_errors_with_the_fix(bad, fragment):
    with pytest.raises(clraster.RenderOptionError, match=re.escape(fragment)):
        RenderOptions(**bad)


def test_values_convert_to_their_kind():
    o = RenderOptions(samples=np.int64(4), near=np.float32(0.5), ambient=1, fast_math=1)
    assert (type(o.samples), type(o.near), type(o.ambient), o.fast_math) == (int, float, float,
                                                                               True)
    text = RenderOptions.from_mapping({"samples": "16", "attenuation": "yes", "near": "0.1"},
                                      text=True)
    assert (text.samples, text.attenuation, text.near) == (16, True, 0.1)
    assert o.with_(shading="flat").shading == "flat" and o.shading == "phong"
    with pytest.raises(clraster.RenderOptionError, match="unknown render option"):
        RenderOptions.from_mapping({"colour": "red"})


def test_cli_rejects_bad_numbers_in_one_line(tmp_path):
    for args in (["--ambient", "nan"], ["--ambient", "-1"], ["--near", "inf"],
                 ["--samples", "1e400"], ["--far", "0"]):
        r = cli("render", SCENES / "course_sample.wrl", "-o", tmp_path / "x.png", *args)
        assert r.returncode == 2, args
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
        assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("fmt", RenderOptions.__dataclass_fields__["depth_format"]
                         .metadata["choices"])
@pytest.mark.parametrize("interpolation", ("perspective", "affine"))
def test_generic_kernel_draws_what_the_specialised_one_draws(renderer, fmt, interpolation):
    """The generic kernel honours every quality setting, so it draws the same image."""
    scene = clraster.load(SCENES / "shaded_sphere.wrl")
    kw = dict(depth_format=fmt, interpolation=interpolation)
    special = renderer.render(scene, 160, 120, **kw)
    generic = renderer.render(scene, 160, 120, generic=True, **kw)
    assert generic.stats["variant"].depth_format == fmt
    assert generic.stats["variant"].interpolation == interpolation
    assert (special.triangle_id >= 0).sum() == 6676
    assert np.array_equal(generic.color, special.color)
    assert np.array_equal(generic.triangle_id, special.triangle_id)
    assert np.array_equal(generic.depth, special.depth)


@pytest.mark.parametrize("shading", ("flat", "gouraud", "phong"))
def test_generic_kernel_keeps_scoped_lights_scoped(renderer, shading):
    """Lights scoped by Separators: the masks address the generic kernel's padded table."""
    scene = clraster.load(SCENES / "primitives_and_lights.wrl")
    assert renderer.plan(scene, 96, 72).variant.light_masks
    plan = renderer.plan(scene, 96, 72, generic=True)
    assert plan.light_slots == (0, 4, 8)            # one light of each kind
    special = renderer.render(scene, 96, 72, shading=shading)
    generic = renderer.render(scene, 96, 72, shading=shading, generic=True)
    assert np.array_equal(generic.color, special.color)


def test_options_object_and_keywords_render_the_same(renderer):
    scene = clraster.load(SCENES / "course_sample.wrl")
    opts = RenderOptions(shading="gouraud", samples=4)
    a = renderer.render(scene, 48, 36, options=opts)
    b = renderer.render(scene, 48, 36, shading="gouraud", samples=4)
    c = renderer.render(scene, 48, 36, options=RenderOptions(shading="gouraud"), samples=4)
    assert np.array_equal(a.color, b.color) and np.array_equal(a.color, c.color)
    with pytest.raises(clraster.RenderOptionError):
        renderer.render(scene, 48, 36, options={"shading": "flat"})
    with pytest.raises(clraster.RenderOptionError):
        renderer.render(scene, 48, 36, colour="red")


def _kernel_reads(filename):
    """The variant options the expanded source of ``filename`` mentions outside comments."""
    text = program.load_source(filename)
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    return {name for name in variants.OPTIONS if re.search(r"\b" + name + r"\b", text)}


@pytest.mark.parametrize("stage", STAGES, ids=lambda s: s.FILE)
def test_each_stage_passes_exactly_the_options_its_kernel_reads(stage):
    assert _kernel_reads(stage.FILE) == set(stage.OPTIONS)


def test_kernels_compare_options_with_generated_names_only():
    for path in sorted((ROOT / "kernels").iterdir()):
        text = re.sub(r"/\*.*?\*/", " ", path.read_text(), flags=re.S)
        for name in variants.ENUMS:
            assert not re.search(r"\b" + name + r"\s*[=!<>]=?\s*\d", text), (path.name, name)
            for code_name in re.findall(r"\b" + name + r"_[A-Z0-9_]+\b", text):
                assert code_name in variants.enum_defines(), (path.name, code_name)
    for path in sorted((ROOT / "kernels").iterdir()):       # no copy of a code in C
        for code_name in variants.enum_defines():
            assert not re.search(r"#\s*define\s+" + code_name + r"\b", path.read_text())
    for name in ("NUM_DIR_LIGHTS", "ATTENUATION", "LIGHT_MASKS", "FAST_MATH"):
        assert name not in _kernel_reads("bin.cl") | _kernel_reads("raster.cl")


def test_import_without_pyopencl():
    """``import clraster`` works where pyopencl is missing; a render then says so."""
    code = ("import sys; sys.modules['pyopencl'] = None\n"
            "import clraster, clraster.bench, clraster.reference, clraster.renderer\n"
            "print(clraster.RenderOptions().shading)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0 and r.stdout.strip() == "phong", r.stderr


def test_no_uname_and_typed_package():
    assert (ROOT / "clraster" / "py.typed").is_file()
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert '"py.typed"' in pyproject and 'license = "MIT"' in pyproject
    for path in (ROOT / "clraster").rglob("*.py"):
        assert "os.uname" not in path.read_text(), path


def test_mixed_good_and_bad_jobs_fail_one_by_one(tmp_path):
    scene = str(SCENES / "course_sample.wrl")
    bad = [{"scene": scene, "camera": [1, 2, 3]}, {"scene": scene, "output": 5},
           {"scene": scene, "name": 7}, {"scene": scene, "samples": 1e400},
           {"scene": scene, "size": "abc"}, {"scene": None}, {"scene": [scene]},
           {"scene": scene, "shading": ["phong"]}, {"scene": scene, "ambient": {"a": 1}},
           {"scene": scene, "width": [1], "height": 3}, {"scene": scene, "size": [1e400, 3]},
           {"scene": scene, "camera": {"position": [[1], 2, 3]}},
           {"scene": scene, "camera": {"fov": [1]}}, {"scene": scene, "ascii": {}},
           {"scene": scene, "ambient": "nan"}, {"scene": scene, "near": -1}]
    good = [{"scene": scene, "output": str(tmp_path / "a.png"), "size": "32x24"},
            {"scene": scene, "output": str(tmp_path / "b.png"), "size": "32x24",
             "samples": "4", "fast_math": "yes"}]
    entries = good[:1] + bad + good[1:]
    # 1e400 is not JSON's; Python's encoder writes it as Infinity, which json.loads reads
    path = tmp_path / "jobs.json"
    path.write_text(json.dumps({"jobs": entries}).replace("Infinity", "1e400"))
    loaded = clraster.load_jobs(path)
    assert len(loaded) == len(entries)
    assert isinstance(loaded[0], clraster.Job) and isinstance(loaded[-1], clraster.Job)
    assert loaded[-1].options == {"samples": 4, "fast_math": True}
    for entry, job in zip(bad, loaded[1:-1]):
        assert isinstance(job, str) and job.startswith(f"{path}: "), (entry, job)
        assert "\n" not in job and len(job) < 300
    results = clraster.render_many([j for j in loaded if not isinstance(j, str)] + loaded[1:3])
    assert [r.ok for r in results] == [True, True, False, False]
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["a.png", "b.png"]
