"""Compiled NLP derivatives, cached on disk: CasADi generates C for the functions IPOPT calls
(objective, constraints, their gradient, Jacobian and the Hessian of the Lagrangian), a C compiler
builds a shared library once, and later solvers of the same NLP load it.

The NLP should be built with ``symbolic="MX"``: its point and interval functions then stay map
nodes, so the generated code holds each small function (and its derivatives) once and loops over
the points, and its size does not grow with the mesh (40 + 20 and 80 + 40 jump meshes both compile
in about 30 s at -O1). An SX-expanded NLP inlines every point: the same jump gave ~0.5 M lines that
took 470 s to compile.

The cache key is a SHA-256 of the serialised NLP (expression graph with its constants), the CasADi
version and the compiler flags, so a changed design or mesh compiles anew and an unchanged one never
does.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca

FLAGS = ["-O1", "-shared", "-fPIC"]


class CompilerError(RuntimeError):
    """No C compiler, or compiling the generated code failed."""


def default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "jumpopt" / "codegen"


def nlp_key(nlp: dict, compiler: str) -> str:
    fn = ca.Function("nlp", [nlp["x"], nlp["p"]] if "p" in nlp else [nlp["x"]], [nlp["f"], nlp["g"]])
    h = hashlib.sha256(fn.serialize().encode())
    h.update(f"{ca.__version__}|{compiler}|{' '.join(FLAGS)}".encode())
    return h.hexdigest()[:24]


def compiled_nlpsol(nlp: dict, opts: dict, cache_dir: Path | str | None = None, compiler: str | None = None,
                    log=print, plugin: str = "ipopt"):
    """An ``nlpsol`` of ``plugin`` (IPOPT or FATROP) whose NLP functions come from a cached shared library.

    Returns (solver, info) with info = {"library", "compiled" (bool), "compile_time_s"}. Raises
    :class:`CompilerError` when no C compiler is found or compiling fails.
    """
    cc = compiler or os.environ.get("CC") or "gcc"
    cache = Path(cache_dir) if cache_dir else default_cache_dir()
    try:
        cache.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=cache, prefix=".probe-")  # noqa: SIM115
        probe.close()
    except OSError as exc:
        raise CompilerError(f"the codegen cache {str(cache)!r} is not a writable folder ({exc.strerror}); "
                            "set solver.codegen_cache_dir") from None
    key = nlp_key(nlp, cc) if plugin == "ipopt" else f"{plugin}_{nlp_key(nlp, cc)}"
    lib = cache / f"nlp_{key}.so"
    info = {"library": str(lib), "compiled": False, "compile_time_s": 0.0}
    if not lib.exists():
        if shutil.which(cc) is None:
            raise CompilerError(f"no C compiler {cc!r} found (set CC)")
        t = time.perf_counter()
        if log:
            log(f"  compiling the NLP's derivatives once ({cc} {FLAGS[0]}; cached in {cache}) ...", flush=True)
        gen = ca.nlpsol("gen", plugin, nlp, {"print_time": False, **({} if plugin == "ipopt" else {
            k: v for k, v in opts.items() if k in ("structure_detection", "nx", "nu", "ng", "N", "equality")})})
        with tempfile.TemporaryDirectory(dir=cache) as tmp:
            src = Path(tmp) / f"nlp_{key}.c"
            # the functions IPOPT calls (what generate_dependencies writes), into a file of its own
            # folder: CodeGenerator.generate takes a prefix, so the process's cwd is left alone
            cg = ca.CodeGenerator(src.name)
            cg.add(gen.oracle())
            for name in gen.get_function():
                cg.add(gen.get_function(name))
            cg.generate(f"{tmp}{os.sep}")
            out = Path(tmp) / lib.name
            r = subprocess.run([cc, *FLAGS, str(src), "-o", str(out), "-lm"], capture_output=True, text=True)
            if r.returncode != 0:
                raise CompilerError(f"{cc} failed on the generated code: {r.stderr.strip()[-300:]}")
            os.replace(out, lib)            # atomic: a half-written library is never loaded
        info.update(compiled=True, compile_time_s=time.perf_counter() - t)
    return ca.nlpsol("nlp", plugin, str(lib), opts), info
