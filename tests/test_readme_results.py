"""The README's generated results are never stale (issue 28 §6): the block records the fingerprint of what
determines its numbers, and this test recomputes it from the tree."""

from __future__ import annotations

import re
from pathlib import Path

from jumpopt.app.provenance import fingerprint
from jumpopt.app.report import BEGIN, END

ROOT = Path(__file__).resolve().parents[1]


def block() -> str:
    text = (ROOT / "README.md").read_text()
    return text.split(BEGIN, 1)[1].split(END, 1)[0]


def recorded() -> tuple[str, list[str]]:
    b = block()
    fp = re.search(r"Fingerprint `([0-9a-f]{12})`", b)
    cmd = re.search(r"from `jumpopt compare ([^`]*?)(?: --[^`]*)?`", b)
    assert fp and cmd, "the README's results block names no fingerprint or no compare command"
    configs = [c for c in cmd.group(1).split() if c.endswith((".yaml", ".yml"))]
    return fp.group(1), configs


def test_the_readme_results_are_current():
    fp, configs = recorded()
    now = fingerprint([ROOT / c for c in configs])
    assert fp == now, (f"README.md's results were made at fingerprint {fp}, the tree is at {now}: regenerate them "
                       "(docs/generators.md: jumpopt compare, then python -m jumpopt.app.report)")


def test_the_fingerprint_moves_with_the_code_and_the_config(tmp_path, monkeypatch):
    """A change of code (not of a docstring or a comment) or of a config moves it."""
    import jumpopt.app.provenance as prov
    paths = [ROOT / "configs" / "model_a.yaml", ROOT / "configs" / "model_b.yaml"]
    base = fingerprint(paths)
    pkg = tmp_path / "jumpopt"
    for p in prov.source_files():
        dst = pkg / p.relative_to(prov.PACKAGE)
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_text(p.read_text())
    monkeypatch.setattr(prov, "PACKAGE", pkg)
    assert fingerprint(paths) == base
    model = pkg / "robot" / "model.py"
    text = model.read_text()
    model.write_text('"""Another docstring."""\n# a comment\n' + text.split('"""', 2)[2])
    assert fingerprint(paths) == base
    model.write_text(text.replace("def range_excursion(", "def range_excursion_renamed("))
    assert fingerprint(paths) != base
    model.write_text(text)
    other = tmp_path / "a.yaml"
    other.write_text(f"extends: {paths[0]}\nproblem:\n  stance_intervals: 81\n")
    assert fingerprint([other, *paths[1:]]) != base
