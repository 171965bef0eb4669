"""Build time, solve time and iterations of the jump NLP per model, scheme and mesh (one run, one machine).

Run: python benchmarks/collocation.py [--quick]   (prints a table; also where IPOPT's time goes)
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from jumpopt import load_config
from jumpopt.jump import JumpProblem

ROOT = Path(__file__).resolve().parents[1]


def main(quick: bool = False) -> list:
    meshes = [(30, 15)] if quick else [(40, 20), (60, 30), (80, 40)]
    rows = []
    for model in ("model_a", "model_b"):
        cfg = load_config(ROOT / "configs" / f"{model}.yaml")
        for scheme in ("hermite-simpson", "trapezoidal"):
            for ns, nf in meshes:
                if scheme == "trapezoidal":
                    ns, nf = 2 * ns, 2 * nf          # same number of collocation points
                t = time.perf_counter()
                jp = JumpProblem(cfg, stance_intervals=ns, flight_intervals=nf, scheme=scheme)
                jp.problem.build()
                t_build = time.perf_counter() - t
                js = jp.solve("deep")
                st = js.solution
                rows.append((cfg.name, scheme, ns, nf, st.n_variables, t_build, st.build_time - t_build,
                             st.solve_time, st.iterations, st.status, st.phases[1].x[-1, 1]))
                print(f"{cfg.name:8s} {scheme:16s} {ns:4d}+{nf:<4d} vars {st.n_variables:6d}  NLP build "
                      f"{t_build:6.2f} s  solver build {st.build_time - t_build:6.2f} s  solve {st.solve_time:7.2f} s "
                      f"{st.iterations:5d} it  ({1e3 * st.solve_time / max(st.iterations, 1):6.1f} ms/it)  "
                      f"{st.status:28s} h = {1e3 * st.phases[1].x[-1, 1]:.1f} mm", flush=True)
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
