"""What a generated result depends on, as one fingerprint: a generated table records it, and a test
recomputes it, so a table whose inputs moved is caught as stale (issue 28 §6).

The fingerprint hashes the **resolved** configs (every default filled in, as ``resolved_config.yaml`` holds
them) and the source of the wings that determine the numbers: the collocation layer, the robot model, the
jump's NLP, the simulator and the tracking controller, the checks, and the baseline (the decomposition
table's shooting), and of the application modules that pick, track and tabulate them. Source is hashed
by its tokens without comments and docstrings, so a comment or a docstring does not make a table stale,
while any change of code does.
"""

from __future__ import annotations

import ast
import hashlib
import io
import tokenize
from pathlib import Path

from jumpopt.config.schema import dump_config, load_config

PACKAGE = Path(__file__).resolve().parents[1]
#: the wings whose code determines a comparison's numbers
RESULT_WINGS = ("collocation", "robot", "jump", "sim", "check", "baseline")
#: and the application modules that pick, track and tabulate them (the guess taken, the summary's numbers,
#: the table's rows)
RESULT_MODULES = ("app/solve.py", "app/compare.py", "app/track.py", "app/mujoco.py", "app/report.py")


def _code(path: Path) -> str:
    """The module's tokens without comments, blank lines and docstrings (tokenize's output does not
    depend on the Python version, unlike an AST dump)."""
    text = path.read_text()
    docstrings = set()
    for node in ast.walk(ast.parse(text)):
        body = getattr(node, "body", None)
        if (isinstance(body, list) and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str)):
            docstrings.add((body[0].lineno, body[0].col_offset))
    skip = (tokenize.COMMENT, tokenize.NL, tokenize.ENCODING)
    return " ".join(tok.string for tok in tokenize.generate_tokens(io.StringIO(text).readline)
                    if tok.type not in skip and not (tok.type == tokenize.STRING and tok.start in docstrings))


def source_files(wings=RESULT_WINGS, modules=RESULT_MODULES) -> list[Path]:
    return sorted([p for w in wings for p in (PACKAGE / w).rglob("*.py")] + [PACKAGE / m for m in modules])


def fingerprint(config_paths, wings=RESULT_WINGS, modules=RESULT_MODULES) -> str:
    """12 hex digits of the hash of the resolved configs (in the order given) and the code of the wings and
    the application modules that make the results."""
    h = hashlib.sha256()
    for path in config_paths:
        h.update(b"config\0" + dump_config(load_config(path)).encode() + b"\0")
    for path in source_files(wings, modules):
        h.update(str(path.relative_to(PACKAGE)).encode() + b"\0" + _code(path).encode() + b"\0")
    return h.hexdigest()[:12]
