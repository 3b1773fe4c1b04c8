"""clraster bench: rows, Pareto marking, CSV columns (a small run, not a timing test)."""
import argparse
import csv
import sys

import pytest

import clraster
from clraster import bench


def test_bench_rows_pareto_and_csv(tmp_path):
    rows, device = bench.run(size=(48, 36), quick=True, scenes=["planes"])
    names = {r.setting for r in rows}
    assert {"default", "depth-zw", "generic-kernel"} <= names
    by = {r.setting: r for r in rows}
    assert by["default"].bad_frac == 0.0            # reversed-Z keeps the near plane in front
    assert by["depth-zw"].bad_frac > 0.5            # standard z/w cannot
    assert any(r.pareto for r in rows)
    for r in rows:                                   # nothing on the front is dominated
        if r.pareto:
            assert not any(o.ms < r.ms and o.psnr > r.psnr for o in rows)
    path = tmp_path / "b.csv"
    bench.write_csv(path, rows)
    with open(path) as f:
        header = next(csv.reader(f))
    assert header[:7] == ["scene", "setting", "ms", "mpix_s", "psnr", "max_err", "bad_frac"]
    md = bench.markdown(rows, "title")
    assert md.count("\n| planes |") == len(rows)
    assert "\n| all | default |" in md


def test_plot_without_matplotlib_fails_before_the_bench(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setattr(bench, "run", lambda *a, **k: pytest.fail("the bench ran"))
    args = argparse.Namespace(size=None, quick=True, device=None, quiet=True, csv=None,
                              markdown=None, plot=str(tmp_path / "p.png"))
    with pytest.raises(clraster.RenderOptionError, match="matplotlib"):
        bench.main(args)
