"""`jumpopt compare` end to end on coarse meshes (the README's main job, made quick)."""

import json
import subprocess
import sys

import pytest

from .helpers import quick_config

QUICK = {"problem": {"stance_intervals": 60, "flight_intervals": 30, "guesses": ["deep"],
                     "joint_ranges_between_points": True},
         "baseline": {"max_simulations_per_start": 4, "workers": 1}}


@pytest.mark.slow
def test_compare_writes_tables_figures_and_gif(tmp_path):
    a = quick_config(tmp_path, "model_a.yaml", name="Model A", **QUICK)
    b = quick_config(tmp_path, "model_b.yaml", name="Model B", **QUICK)
    out = tmp_path / "cmp"
    r = subprocess.run([sys.executable, "-m", "jumpopt", "compare", str(a), str(b), "--out", str(out),
                        "--baseline-starts", "1", "--track-trials", "3", "--paper-class"], capture_output=True,
                       text=True)
    res = json.loads((out / "comparison.json").read_text())
    # the exit status is the trust level reached (3 mismatched trials: robust or only verified)
    assert r.returncode == res["exit_status"] in (0, 4), r.stdout[-2000:] + r.stderr[-2000:]
    ma, mb = res["models"]
    assert ma["name"] == "Model A" and ma["height_ratio_to_first"] == 1.0
    assert mb["height_ratio_to_first"] == pytest.approx(mb["jump_height_m"] / ma["jump_height_m"])
    for k in ("jump_height_m", "inclination_deg", "peak_knee_torque_Nm", "verification", "config", "baseline"):
        assert k in ma
    md = (out / "comparison.md").read_text()
    assert "584" in md and "450" in md and "550" in md and "419" in md and "Static power reduction" in md
    for f in ("motion_strips.png", "fig11_comparison.png", "jumps.gif", "model_a/summary.json",
              "model_b/trajectory.csv", "model_a/baseline/starts.csv"):
        assert (out / f).stat().st_size > 0, f
    assert (out / "jumps.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    r2 = subprocess.run([sys.executable, "-m", "jumpopt", "compare", str(a), str(b), "--out", str(out)],
                        capture_output=True, text=True)
    assert r2.returncode == 2 and "--force" in r2.stderr
    assert ma["verified"] and mb["verified"] and res["ok"] is (res["exit_status"] == 0)
    for m in (ma, mb):
        assert m["trust"]["level"] in ("verified", "robust") and m["trust"]["robust"]["trials"] == 3
    assert "trust level" in md and ("**verified**" in md or "**robust**" in md)
    # one plan, one answer: the plan compare tracked is the one jumpopt track reads from the folder
    r3 = subprocess.run([sys.executable, "-m", "jumpopt", "track", str(out / "model_a"), "--trials", "3",
                         "--out", str(tmp_path / "track_a")], capture_output=True, text=True)
    assert r3.returncode == ma["exit_status"], r3.stderr[-2000:]
    again = json.loads((tmp_path / "track_a" / "tracking.json").read_text())
    mine = json.loads((out / "model_a" / "tracking" / "tracking.json").read_text())
    h = again["nominal"]["apex_height_m"]
    assert h == mine["nominal"]["apex_height_m"] == ma["tracking"]["nominal_apex_height_m"]
    trials = (out / "model_a" / "tracking" / "trials.csv").read_bytes()
    assert (tmp_path / "track_a" / "trials.csv").read_bytes() == trials
    assert "mesh hermite-simpson 60+30" in md and "commit " in md
    # each optimum tracked (nominal + 3 mismatched trials) and re-solved with the body held within +-30 deg
    for m in (ma, mb):
        t = m["tracking"]
        assert t["trials"] == 3 and 0 <= t["success_rate"] <= 1 and t["nominal_outcome"]
        assert m["body_band"]["band_deg"] == 30 and m["body_band"]["jump_height_m"] > 0.2
    for f in ("model_a/tracking/tracking.json", "model_b/tracking/trials.csv", "model_a/body_band/summary.json"):
        assert (out / f).stat().st_size > 0, f
    assert "tracked by eq. (26)" in md and "body held within ±30°" in md
    # the decomposition: the paper's class by collocation (a subset of free torques) and by shooting
    for m in (ma, mb):
        bc = m["bspline_collocation"]
        assert bc["success"] and bc["jump_height_m"] <= m["jump_height_m"] * (1 + 1e-6)
        assert m["baseline"]["starts"] == 1 and m["baseline"]["budget"] == 4
    assert "decomposed" in md and "B-spline class, collocation" in md and "B-spline class, shooting (1 starts" in md
    assert f"{ma['bspline_collocation']['jump_height_m'] / mb['bspline_collocation']['jump_height_m']:.3f}" in md
    assert (out / "model_b/bspline_collocation/summary.json").stat().st_size > 0


def test_decomposition_table_from_a_comparison():
    """The decomposition's cells come from each method's summary: heights, the ratio to the first
    model per method, a dash where a method did not run or failed; no table without a B-spline run."""
    from jumpopt.app.compare import decomposition_lines

    def figures(h, beta=1.0, hip=1.0, knee=2.0, spring=0.0, ok=True):
        return {"success": ok, "verified": ok, "jump_height_m": h, "inclination_deg": beta, "peak_hip_torque_Nm": hip,
                "peak_knee_torque_Nm": knee, "peak_spring_energy_J": spring, "takeoff_time_s": 0.2,
                "max_joint_range_excursion_deg": 0.0}
    a = {"name": "Model A", **figures(0.6, spring=3.2), "bspline_collocation": figures(0.32, spring=3.0)}
    b = {"name": "Model B", **figures(0.5), "bspline_collocation": figures(0.30, ok=False)}
    assert decomposition_lines({"models": [{"name": "Model A", **figures(0.6)}]}) == []
    lines = decomposition_lines({"models": [a, b]})
    text = "\n".join(lines)
    assert "B-spline class, shooting" not in text          # not run: no column
    ratio = next(x for x in lines if x.startswith("| height ratio"))
    assert ratio.split(" | ")[1:] == ["1.30", "–", "1.200 |"]     # paper 584/450; B's class failed; free
    heights = next(x for x in lines if x.startswith("| Model A: CoG apex"))
    assert heights.split(" | ")[1:] == ["584", "320.0", "600.0 |"]
    assert "| Model A: peak spring energy [J] | – | 3.000 | 3.200 |" in lines
    assert not any(x.startswith("| Model B: peak spring energy") for x in lines)
