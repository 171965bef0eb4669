"""Small configs for quick solves in tests (coarse meshes, few starts)."""

import importlib.util
import os
from pathlib import Path

import yaml

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load_example(name):
    """An example script as a module (examples/ is not a package)."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def quick_config(tmp_path, base="model_a.yaml", name="quick", **sections):
    data = {"extends": str(CONFIGS / base), "name": name}
    data.update(sections)
    p = tmp_path / f"{name.replace(' ', '_')}.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def group_alive(pgid: int) -> bool:
    """Whether a process group still has a live member."""
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True
