"""Robustness walks in MuJoCo: the perturbations reach the simulated model, and the table."""
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeline import store
from pipeline.compose import compose
from pipeline.config import ConfigError
from pipeline.mjcf import mjcf
from pipeline.robot import build_geometry
from pipeline.schedule import ContactSchedule
from pipeline.sim import perturbed, simulate
from pipeline.sim_control import TorqueNoise
from pipeline.validate_config import Perturbation, ValidateConfig

ROOT = Path(__file__).resolve().parent.parent
mujoco = pytest.importorskip("mujoco")


def test_perturbed_model_has_the_perturbed_mass_slope_and_friction():
    cfg = compose(["terrain=ramp_down_5deg"])
    geom = build_geometry(cfg.robot)
    torso = next(b for b in geom.bodies if b.parent is None)
    p = Perturbation("test", torso_mass_scale=1.1, friction=0.4, slope_error=1.0)
    g, t = perturbed(geom, cfg.terrain, p)
    assert g.mass == pytest.approx(geom.mass + 0.1 * torso.mass, rel=1e-12)
    model = mujoco.MjModel.from_xml_string(mjcf(g, t))
    assert sum(model.body_mass) == pytest.approx(g.mass, rel=1e-9)
    assert t.slope == pytest.approx(cfg.terrain.slope + np.radians(1.0), rel=1e-12)
    assert model.geom_friction[0][0] == pytest.approx(0.4)
    # the nominal perturbation changes nothing
    g0, t0 = perturbed(geom, cfg.terrain, Perturbation())
    assert g0 == geom and t0 == cfg.terrain
    stairs = compose(["terrain=stair_up"]).terrain
    with pytest.raises(ValueError, match="stairs"):
        perturbed(geom, stairs, Perturbation("slope", slope_error=1.0))


def test_torque_noise_is_seeded_held_and_scaled():
    limit = np.array([100.0, 50.0])
    a, b = TorqueNoise(limit, 0.05, 0.01, 3), TorqueNoise(limit, 0.05, 0.01, 3)
    t = np.arange(0.0, 20.0, 0.0005)
    xa = np.array([a(s) for s in t])
    assert np.array_equal(xa, np.array([b(s) for s in t]))  # seeded
    assert np.array_equal(xa[0], xa[19])  # held for 10 ms (20 control steps)
    assert not np.array_equal(xa[0], xa[20])
    std = xa[::20].std(axis=0)
    assert std == pytest.approx(0.05 * limit, rel=0.1)
    assert not TorqueNoise(limit, 0.0, 0.01, 0)(0.0).any()


def test_bad_perturbation_fails_naming_the_key():
    vcfg = ValidateConfig(perturbations=[Perturbation("x", torso_mass_scale=0.0)])
    with pytest.raises(ConfigError, match=r"perturbations\[0\]\.torso_mass_scale"):
        vcfg.check()
    with pytest.raises(ConfigError, match="perturbation.torque_noise"):
        ValidateConfig(perturbation=Perturbation(torque_noise=-1.0)).check()
    stairs = compose(["terrain=stair_up"]).terrain
    with pytest.raises(ConfigError, match="perturbation.slope_error"):
        ValidateConfig(terrain=stairs, perturbation=Perturbation(slope_error=1.0)).check()


def test_torque_noise_degrades_tracking_in_mujoco(stored_run):
    """Physics, not bookkeeping: noise of 30 % of the limit must show in the tracking error."""
    _, res, cfg = stored_run
    geom = build_geometry(cfg.robot)
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    vcfg = ValidateConfig(steps=1, gif=False)
    clean = simulate(geom, cfg.terrain, sched, res.trajectory, vcfg)
    noisy = simulate(geom, cfg.terrain, sched, res.trajectory,
                     replace(vcfg, perturbation=Perturbation("n", torque_noise=0.3)))
    assert max(noisy.rms.values()) > 1.5 * max(clean.rms.values())


def test_validate_robustness_stores_one_row_per_perturbation(stored_run, tmp_path):
    run, res, _ = stored_run
    proc = subprocess.run([sys.executable, "-m", "pipeline.validate", f"run={run}",
                           "terrain=flat", "steps=1", "gif=false", "robustness=true",
                           "output=json"], cwd=ROOT, capture_output=True, text=True,
                          timeout=600, env={**__import__("os").environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    rob = store.load_robustness(run)
    names = [p.name for p in ValidateConfig().perturbations]
    assert list(rob["perturbation"]) == names == [r["perturbation"] for r in out["robustness"]]
    assert (rob["seed"] == res.seed).all() and (rob["steps_requested"] == 1).all()
    assert rob.loc[rob["perturbation"] == "friction 0.4", "friction_sim"].item() == 0.4
    assert set(rob["friction_sim"]) == {0.4, 0.6}
    from analysis.validation import write_validation_report

    files = write_validation_report(run, tmp_path / "rep")
    text = files["robustness_md"].read_text()
    assert "torso mass +10 %" in text and "nominal" in text
