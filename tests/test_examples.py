"""Every example runs in its quick mode, so none can rot."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", sorted(p.stem for p in EXAMPLES.glob("*.py")))
def test_example_has_docstring_and_main(name):
    mod = _load(name)
    assert mod.__doc__ and len(mod.__doc__.strip()) > 40
    assert callable(mod.main)


def test_static_power_example(tmp_path):
    r = _load("static_power").main(quick=True, out=tmp_path)
    assert 0.45 <= r <= 0.5 and (tmp_path / "static_power.png").exists()


@pytest.mark.slow
def test_compare_models_example(tmp_path):
    h = _load("compare_models").main(quick=True, out=tmp_path)
    assert h["Model A"] > h["Model B"] > 0.2
    assert (tmp_path / "compare_strips.png").exists()


@pytest.mark.slow
def test_shooting_vs_collocation_example():
    r = _load("shooting_vs_collocation").main(quick=True)
    assert r["collocation"]["jump_height_m"] > 0.3


@pytest.mark.slow
def test_spring_sweep_example(tmp_path):
    h = _load("spring_stiffness_sweep").main(quick=True, out=tmp_path)
    assert len(h) == 2 and np.all(np.isfinite(h))
