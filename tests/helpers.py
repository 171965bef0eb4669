"""Small configs for quick solves in tests (coarse meshes, few starts)."""

from pathlib import Path

import yaml

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def quick_config(tmp_path, base="model_a.yaml", name="quick", **sections):
    data = {"extends": str(CONFIGS / base), "name": name}
    data.update(sections)
    p = tmp_path / f"{name.replace(' ', '_')}.yaml"
    p.write_text(yaml.safe_dump(data))
    return p
