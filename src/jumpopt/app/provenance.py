"""What a generated result depends on, as one fingerprint: a generated table records it, and a test
recomputes it, so a table whose inputs moved is caught as stale (issue 28 §6).

The fingerprint hashes the **resolved** configs (every default filled in, as ``resolved_config.yaml`` holds
them) and the source of the wings that determine the numbers: the collocation layer, the robot model, the
jump's NLP, the simulator and the tracking controller, the checks, and the baseline (the decomposition
table's shooting). Source is hashed by its syntax
tree without docstrings, so a comment or a docstring does not make a table stale, while any change of code
does.
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import Path

from jumpopt.config.schema import dump_config, load_config

PACKAGE = Path(__file__).resolve().parents[1]
#: the wings whose code determines a comparison's numbers
RESULT_WINGS = ("collocation", "robot", "jump", "sim", "check", "baseline")


def _code(path: Path) -> str:
    """The syntax tree of a module without its docstrings (comments are not in it)."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(body, list) and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str)):
            body[0] = ast.Pass()
    return ast.dump(tree, annotate_fields=False)


def source_files(wings=RESULT_WINGS) -> list[Path]:
    return sorted(p for w in wings for p in (PACKAGE / w).rglob("*.py"))


def fingerprint(config_paths, wings=RESULT_WINGS) -> str:
    """12 hex digits of the hash of the resolved configs (in the order given) and the wings' code."""
    h = hashlib.sha256()
    for path in config_paths:
        h.update(b"config\0" + dump_config(load_config(path)).encode() + b"\0")
    for path in source_files(wings):
        h.update(str(path.relative_to(PACKAGE)).encode() + b"\0" + _code(path).encode() + b"\0")
    return h.hexdigest()[:12]
