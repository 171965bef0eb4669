"""A success rate always comes with its height (issue 28 §3, §7): the tracked height of the trials, the
success rate at shares of the planned CoG rise, the bimodality rule, and ``tracking.min_height_fraction``."""

import dataclasses

import numpy as np
import pytest
import yaml

from jumpopt import ConfigError, Robot, load_config
from jumpopt.robot.layout import Q
from jumpopt.sim.controller import Reference
from jumpopt.sim.simulator import SimResult
from jumpopt.sim.trials import FAILURE_MEANING, FAILURES, classify, summarize_trials

from .conftest import CONFIGS

PLAN_APEX, Z0 = 0.5, 0.1            # the plan's CoG apex and initial CoG height [m]: a 0.4 m rise


def _row(success, failures, h, highest=None):
    return {"success": success, "failures": failures, "status": "apex" if h is not None else "slip",
            "apex_height_m": h, "highest_cog_m": highest if highest is not None else h}


#: hand-made trials; their CoG rise as a share of the plan's: 1.0, 0.875, 0.6, (0.125), 0.825, 0.525
ROWS = [_row(True, "", 0.50), _row(True, "", 0.45), _row(True, "", 0.34),
        _row(False, "slip", None, highest=0.15),           # no apex: counted at its highest CoG, 0.15 m
        _row(False, "fall", 0.43),                           # an apex, but a failure of another kind
        _row(False, "short", 0.31)]                          # short only (as if min_height_fraction 0.6)


def test_summary_quotes_the_height_with_the_rate():
    s = summarize_trials(ROWS, 6, PLAN_APEX, Z0)
    assert s["success_rate"] == pytest.approx(3 / 6)
    assert s["failures"]["slip"] == 1 and s["failures"]["fall"] == 1 and s["failures"]["short"] == 1
    th = s["tracked_height"]
    assert th["plan_cog_rise_m"] == pytest.approx(0.4)
    # successful: 0.34, 0.45, 0.50 -> median 0.45; 5th percentile 0.34 + 0.05 * 2 * (0.45 - 0.34) = 0.351
    ok = th["successful"]
    assert ok["n"] == 3
    assert ok["median_m"] == pytest.approx(0.45, abs=1e-12) and ok["q05_m"] == pytest.approx(0.351, abs=1e-12)
    assert ok["median_fraction"] == pytest.approx(0.875, abs=1e-12)          # (0.45 - 0.1) / 0.4
    assert ok["q05_fraction"] == pytest.approx(0.6275, abs=1e-12)            # (0.351 - 0.1) / 0.4
    # all: 0.15, 0.31, 0.34, 0.43, 0.45, 0.50 -> median 0.385; 5th percentile 0.15 + 0.25 * 0.16 = 0.19
    al = th["all"]
    assert al["n"] == 6
    assert al["median_m"] == pytest.approx(0.385, abs=1e-12) and al["q05_m"] == pytest.approx(0.19, abs=1e-12)
    assert al["median_fraction"] == pytest.approx(0.7125, abs=1e-12)
    assert al["q05_fraction"] == pytest.approx(0.225, abs=1e-12)
    # success at 50 %: 1.0, 0.875, 0.6 and the short one's 0.525 (the fall and the slip never); 80 %: 1.0,
    # 0.875; 90 %: 1.0
    rates = s["success_rate_at_height_fraction"]
    assert list(rates) == ["0.5", "0.8", "0.9"]
    assert rates["0.5"] == pytest.approx(4 / 6) and rates["0.8"] == pytest.approx(2 / 6)
    assert rates["0.9"] == pytest.approx(1 / 6)
    # near the plan (|fraction - 1| <= 0.1): the 1.0 only; low (< 0.5): the slip's 0.125; each >= 10 %
    m = s["height_modes"]
    assert m["near_plan_share"] == pytest.approx(1 / 6) and m["low_share"] == pytest.approx(1 / 6)
    assert m["bimodal"] is True
    # the same without the low trial is not bimodal
    m2 = summarize_trials(ROWS[:3], 3, PLAN_APEX, Z0)["height_modes"]
    assert m2["low_share"] == 0.0 and m2["bimodal"] is False
    # the apex quantiles of old stay (the five trials that reached an apex)
    assert s["apex_height_m"]["n"] == 5
    # without the plan's heights: no height block (what a caller without a plan gets)
    assert "tracked_height" not in summarize_trials(ROWS, 6)


def _classify_at(cfg, rise_share, min_height_fraction):
    """A hand-made apex whose CoG rose ``rise_share`` of the plan's 0.4 m rise, classified."""
    robot = Robot(cfg.robot)
    q0 = robot.initial_q(cfg.initial_posture)
    z0 = float(q0[Q["z_G"]])
    q1 = q0.copy()
    q1[Q["z_G"]] = z0 + rise_share * 0.4              # the whole leg lifted: the toe clears the ground
    tk = np.arange(0.0, 0.1, 2e-3)
    table = {ph: np.tile(q0[Q.joints], (len(tk), 1)) for ph in ("stance", "flight")}
    ref = Reference(2e-3, tk, table, table, table, 0.05, 0.1, {"apex_height_m": z0 + 0.4}, z0)
    res = SimResult(t=np.array([0.0, 0.1]), q=np.array([q0, q1]), dq=np.zeros((2, 5)), tau=np.zeros((2, 2)),
                    f=np.zeros((2, 3)), phase=np.array(["stance", "flight"]), status="apex",
                    events={"takeoff": 0.05, "apex": 0.1})
    st = dataclasses.replace(cfg.tracking, min_height_fraction=min_height_fraction)
    return classify(res, robot, ref, st)


def test_min_height_fraction_makes_a_low_trial_short(cfg_a):
    assert "short" in FAILURES and "short" in FAILURE_MEANING
    assert cfg_a.tracking.min_height_fraction == 0.0                  # the default: today's rates
    low, high = _classify_at(cfg_a, 0.6, 0.0), _classify_at(cfg_a, 0.95, 0.0)
    assert low["success"] and high["success"]                          # whatever the height, by default
    assert low["rise_fraction"] == pytest.approx(0.6)
    low, high = _classify_at(cfg_a, 0.6, 0.8), _classify_at(cfg_a, 0.95, 0.8)
    assert not low["success"] and low["failures"] == "short"
    assert high["success"] and high["failures"] == ""


@pytest.mark.parametrize("value", [-0.1, 1.5])
def test_min_height_fraction_outside_0_1_is_refused(tmp_path, value):
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump({"extends": str(CONFIGS / "model_a_fast.yaml"),
                                 "tracking": {"min_height_fraction": value}}))
    with pytest.raises(ConfigError) as ei:
        load_config(p)
    msg = str(ei.value)
    assert "\n" not in msg and str(p) in msg
    assert f"tracking.min_height_fraction = {value}" in msg and "[0, 1]" in msg
    ok = tmp_path / "ok.yaml"                                          # the ends of [0, 1] are allowed
    ok.write_text(yaml.safe_dump({"extends": str(CONFIGS / "model_a_fast.yaml"),
                                  "tracking": {"min_height_fraction": 1.0}}))
    assert load_config(ok).tracking.min_height_fraction == 1.0


def test_cli_refuses_a_bad_min_height_fraction_exit_2(tmp_path):
    import subprocess
    import sys
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump({"extends": str(CONFIGS / "model_a_fast.yaml"),
                                 "tracking": {"min_height_fraction": -0.1}}))
    r = subprocess.run([sys.executable, "-m", "jumpopt", "statics", str(p), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "tracking.min_height_fraction = -0.1" in r.stderr
