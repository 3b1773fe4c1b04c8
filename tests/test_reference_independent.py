"""The reference ray caster shares the view policy with the pipeline, not its code."""
import ast

import clraster
from clraster.scene import view

from conftest import ROOT, SCENES

#: the host-device data contract (struct layouts, fixed-point format): device-free, and the
#: twins of the stages must produce the same records
CONTRACT = {"clraster.layout"}


def _imports(path):
    """Absolute names of the clraster modules ``path`` imports."""
    tree = ast.parse(path.read_text())
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")
            base = base[:len(base) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}
    return out


def test_reference_imports_nothing_of_the_pipeline():
    for path in sorted((ROOT / "clraster" / "reference").glob("*.py")):
        pipeline = {m for m in _imports(path) if m.startswith("clraster.pipeline")}
        assert not pipeline, f"{path.name} imports {sorted(pipeline)}"
    raycast = _imports(ROOT / "clraster" / "reference" / "raycast.py")
    assert not {m for m in raycast if m.startswith("clraster.pipeline")}
    assert not {m for m in _imports(ROOT / "clraster" / "scene" / "view.py")
                if m.startswith("clraster.pipeline") or m == "pyopencl"}


def test_view_policy_is_what_both_renderers_use(renderer):
    scene = clraster.load(SCENES / "primitives_and_lights.wrl")
    v = view.resolve_view(scene)
    frame = renderer.render(scene, 64, 48)
    assert (frame.stats["near"], frame.stats["far"]) == (v.near, v.far)
    lights, ids = view.view_lights(scene, v)
    assert ids == view.light_table_order(scene)
    kinds = [type(li).__name__ for li in lights]
    assert kinds == sorted(kinds, key=["DirectionalLight", "PointLight", "SpotLight"].index)
    plan = renderer.plan(scene, 64, 48)
    assert (plan.variant.num_dir_lights, plan.variant.num_point_lights,
            plan.variant.num_spot_lights) == view.count_kinds(lights)
