"""Build time, solve time and iterations of the jump NLP per model, scheme and mesh (one run, one machine).

Run: python benchmarks/collocation.py [--quick] [--markdown docs/performance.md]
(prints a table, with where IPOPT's time goes; --markdown also writes it into that file between
the markers <!-- benchmark:begin --> and <!-- benchmark:end -->, dated, with the command)
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import casadi as ca

from jumpopt import load_config
from jumpopt.jump.problem import JumpProblem

ROOT = Path(__file__).resolve().parents[1]


def _run(cfg, ns, nf, scheme, symbolic="SX", ipopt=None, guess="medium", label="", codegen_dir=None):
    t = time.perf_counter()
    jp = JumpProblem(cfg, stance_intervals=ns, flight_intervals=nf, scheme=scheme)
    jp.ocp.sym = getattr(ca, symbolic)
    if codegen_dir is not None:                  # compiled NLP functions, cached in codegen_dir
        jp.ocp.codegen, jp.ocp.codegen_dir = True, codegen_dir
    t_nlp = jp.ocp.build()                    # transcription alone
    t_build = time.perf_counter() - t            # with the robot model and phase description
    js = jp.solve(guess, ipopt_options=ipopt)
    st = js.collocation
    t_solver = st.build_time - t_nlp             # IPOPT solver creation (and compiling, if any)
    ip = js.collocation.info["ipopt_stats"]
    evals = {k: ip.get(f"t_wall_nlp_{k}", 0.0) for k in ("hess_l", "jac_g", "g", "grad_f", "f")}
    rest = st.solve_time - sum(evals.values())           # IPOPT itself and MUMPS
    row = (cfg.name, scheme, symbolic, ns, nf, st.n_variables, t_build, t_solver,
           st.solve_time, st.iterations, evals["hess_l"], evals["jac_g"], rest, st.status, js.apex_height_m)
    print(f"{cfg.name:8s} {scheme:16s} {symbolic} {label:22s} {ns:4d}+{nf:<4d} vars {st.n_variables:6d}  NLP build "
          f"{t_build:5.2f} s  solver build {t_solver:5.2f} s  solve {st.solve_time:6.2f} s "
          f"{st.iterations:4d} it ({1e3 * st.solve_time / max(st.iterations, 1):5.1f} ms/it: Hessian "
          f"{evals['hess_l']:5.2f} s, Jacobian {evals['jac_g']:5.2f} s, IPOPT+MUMPS {rest:5.2f} s)  "
          f"{st.status:20s} h = {1e3 * js.apex_height_m:.1f} mm", flush=True)
    return row


def main(quick: bool = False) -> list:
    """From the "medium" guess, on the configs' graded meshes."""
    meshes = [(30, 15)] if quick else [(40, 20), (80, 40)]
    rows = []
    for model in ("model_a", "model_b"):
        cfg = load_config(ROOT / "configs" / f"{model}.yaml")
        for scheme in ("hermite-simpson", "trapezoidal", "radau-3"):
            for ns, nf in meshes:
                if scheme == "trapezoidal":
                    ns, nf = 2 * ns, 2 * nf          # same number of collocation points
                rows.append(_run(cfg, ns, nf, scheme))
        if not quick:
            pr = cfg.problem
            ns, nf, sch = pr.stance_intervals, pr.flight_intervals, pr.scheme
            # the MX transcription on the default mesh
            rows.append(_run(cfg, ns, nf, sch, "MX"))
            # IPOPT's default barrier strategy and MUMPS ordering (what the configs set instead)
            rows.append(_run(cfg, ns, nf, sch, ipopt={"mu_strategy": "adaptive", "mumps_pivot_order": 7},
                             label="adaptive mu, auto order"))
            # compiled NLP functions (solver.codegen): the first solve compiles, the second loads
            with tempfile.TemporaryDirectory() as cache:
                for n_s, n_f in ((ns, nf), (ns // 2, nf // 2)):
                    for what in ("compiles", "cached"):
                        rows.append(_run(cfg, n_s, n_f, sch, "MX", codegen_dir=cache, label=f"codegen, {what}"))
            # the doubled mesh warm-started from the default one (what `jumpopt solve --refine` does)
            coarse = JumpProblem(cfg).solve("medium")
            rows.append(_run(cfg, 2 * ns, 2 * nf, sch, guess=coarse, label="warm start (--refine)"))
    return rows


COLUMNS = ("model", "scheme", "transcription", "stance", "flight", "variables", "NLP build [s]", "solver build [s]",
           "solve [s]", "iterations", "Hessian [s]", "Jacobian [s]", "IPOPT + MUMPS [s]", "status", "apex [mm]")


def markdown(rows, command: str) -> str:
    lines = [f"_Generated on {time.strftime('%Y-%m-%d')} by `{command}` (one run, this machine)._", "",
             "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        cells = [f"{v:.2f}" if isinstance(v, float) else str(v) for v in r[:-1]] + [f"{1e3 * r[-1]:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_markdown(path: Path, text: str) -> None:
    begin, end = "<!-- benchmark:begin -->", "<!-- benchmark:end -->"
    doc = path.read_text()
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    path.write_text(head + begin + "\n" + text + end + tail)


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    rows = main(quick=quick)
    if "--markdown" in sys.argv:
        target = Path(sys.argv[sys.argv.index("--markdown") + 1])
        write_markdown(target, markdown(rows, "python " + " ".join(sys.argv)))
