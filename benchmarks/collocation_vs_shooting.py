"""Best objective reached against wall time: shooting with an increasing number of starts against one
collocation solve, on Models A and B, in one run on the same machine. Writes a table and a plot.

Run: python benchmarks/collocation_vs_shooting.py [--starts 64] [--out results/benchmarks]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from jumpopt import load_config  # noqa: E402
from jumpopt.baseline.shooting import multistart  # noqa: E402
from jumpopt.check.metrics import jump_metrics  # noqa: E402
from jumpopt.jump.problem import JumpProblem  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--starts", type=int, default=64)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "results" / "benchmarks"))
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    lines = ["| model | method | wall time [s] | best objective | height [mm] |", "|---|---|---|---|---|"]
    for i, model in enumerate(("model_a", "model_b")):
        cfg = load_config(ROOT / "configs" / f"{model}.yaml")
        t0 = time.perf_counter()
        stamps = []
        multistart(cfg, a.starts, a.workers, 0, progress=True,
                   on_result=lambda r, st=stamps, t0=t0: st.append((time.perf_counter() - t0, r["objective"],
                                                                    r["jump_height_m"])))
        t_sh = np.array([s[0] for s in stamps])
        best = np.minimum.accumulate([s[1] for s in stamps])
        ax.step(t_sh, best, where="post", color=f"C{i}", label=f"{cfg.name}: shooting ({a.starts} starts)")
        k = int(np.argmin([s[1] for s in stamps]))
        lines.append(f"| {cfg.name} | shooting, {a.starts} starts | {t_sh[-1]:.1f} | {best[-1]:.4f} | "
                     f"{'-' if stamps[k][2] is None else f'{1e3 * stamps[k][2]:.1f}'} |")
        t = time.perf_counter()
        js = JumpProblem(cfg).solve()
        t_c = time.perf_counter() - t
        m = jump_metrics(js.trajectory, cfg)
        ax.plot([t_c], [m["objective"]], "*", ms=14, color=f"C{i}", label=f"{cfg.name}: collocation")
        lines.append(f"| {cfg.name} | collocation | {t_c:.1f} | {m['objective']:.4f} | "
                     f"{1e3 * m['jump_height_m']:.1f} |")
    ax.set(xscale="log", xlabel="wall time [s]", ylabel="best objective, eq. (46) (lower is better)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "collocation_vs_shooting.png", dpi=110)
    (out / "collocation_vs_shooting.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
