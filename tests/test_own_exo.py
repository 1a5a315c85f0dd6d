"""Bring your own exoskeleton: examples/my_exo (URDF + joint map and signs) end to end, and signs."""

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd
import pytest

from exowalk.cli import main
from exowalk.config import ExowalkConfig, config_from_dict, load_config
from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS
from exowalk.model import describe, plant_model, to_urdf
from exowalk.model.urdf import bias, mass_matrix

EX = Path(__file__).resolve().parents[1] / "examples" / "my_exo"
TOML = EX / "my_exo.toml"
URDF = EX / "my_exo.urdf"


@pytest.fixture(scope="module")
def cfg():
    return load_config(TOML)


def _urdf_mass(path: Path) -> float:
    return sum(float(m.get("value")) for m in ET.parse(path).getroot().iter("mass"))


def test_my_exo_differs_from_the_builtin_model_and_its_mass_is_the_urdfs(cfg):
    pm = plant_model(cfg)
    m_urdf = _urdf_mass(URDF)
    assert m_urdf == pytest.approx(43.5)
    assert pm.mj.body_mass.sum() == pytest.approx(m_urdf, rel=1e-12)
    pin_model = pm.pinocchio(cfg).model  # the pelvis, welded to the world, sits in inertias[0]
    assert sum(I.mass for I in pin_model.inertias) == pytest.approx(m_urdf, rel=1e-12)
    builtin = ExowalkConfig()
    assert cfg.body.thigh_length != builtin.body.thigh_length
    assert cfg.body.shank_length != builtin.body.shank_length
    assert m_urdf != pytest.approx(plant_model(builtin).mj.body_mass.sum(), rel=1e-3)


def test_relative_path_is_read_relative_to_the_toml(cfg):
    assert Path(cfg.plant.user_model.path) == EX / "my_exo.urdf"
    assert Path(cfg.plant.user_model.path).is_absolute()  # config_to_toml writes a path that loads anywhere


def test_planned_angles_put_the_urdfs_ankles_where_the_planner_put_them(cfg):
    """Joint map, signs and the [body] geometry agree with the URDF: forward kinematics of the
    planned angles on the user's model gives the planner's ankle positions (relative to the hips)."""
    from exowalk.planning import plan_gait

    plan = plan_gait(cfg)
    pm = plant_model(cfg)
    d = mujoco.MjData(pm.mj)
    bid = {s: mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_BODY, f"{s}_shank") for s in ("left", "right")}
    hid = {s: mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_BODY, f"{s}_thigh") for s in ("left", "right")}
    sig, q = plan.signals, plan.trajectory.q
    for k in np.linspace(0, len(q) - 1, 25).astype(int):
        d.qpos[pm.qpos_index] = q[k]
        mujoco.mj_kinematics(pm.mj, d)
        for side, s in (("left", "l"), ("right", "r")):
            ankle = d.xpos[bid[side]] + d.xmat[bid[side]].reshape(3, 3) @ np.array([0, 0, -cfg.body.shank_length])
            model = ankle - d.xpos[hid[side]]
            planned = np.array([sig[f"{s}ankle_{a}"][k] - sig[f"{s}hip_{a}"][k] for a in "xyz"])
            assert np.allclose(model, planned, atol=1e-4), (k, side, model, planned)


def _builtin_urdf_with_flipped(tmp_path, flip: tuple[str, ...]) -> Path:
    """The built-in model's URDF with the axes of ``flip`` negated and their limits mirrored,
    as a CAD tool with the other convention would write it."""
    root = ET.fromstring(to_urdf(describe(ExowalkConfig())))
    for el in root.iter("joint"):
        if el.get("name") in flip:
            ax = el.find("axis")
            ax.set("xyz", " ".join(str(-float(v)) for v in ax.get("xyz").split()))
            lim = el.find("limit")
            lo, hi = float(lim.get("lower")), float(lim.get("upper"))
            lim.set("lower", repr(-hi)), lim.set("upper", repr(-lo))
    p = tmp_path / "flipped.urdf"
    p.write_text(ET.tostring(root, encoding="unicode"))
    return p


def test_signs_undo_a_flipped_axis(tmp_path):
    """A URDF whose joints turn the other way, with signs -1, is the built-in model again:
    same gravity torques, mass matrix and ranges in MuJoCo and in Pinocchio."""
    flip = ("lhp", "rkp", "rhr")
    path = _builtin_urdf_with_flipped(tmp_path, flip)
    um = {"path": str(path), "joints": {j: j for j in JOINTS}}
    ref_cfg = ExowalkConfig()
    ref = plant_model(ref_cfg)
    wrong = plant_model(config_from_dict({"plant": {"user_model": um}}))
    cfg = config_from_dict({"plant": {"user_model": {**um, "signs": {j: -1 for j in flip}}}})
    pm = plant_model(cfg)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-0.3, 0.6, 6)
        g = {}
        for name, p in (("ref", ref), ("user", pm), ("wrong", wrong)):
            d = mujoco.MjData(p.mj)
            d.qpos[p.qpos_index] = q
            mujoco.mj_forward(p.mj, d)
            g[name] = d.qfrc_bias[p.dof_index].copy()
        assert np.allclose(g["user"], g["ref"], rtol=1e-9, atol=1e-9)
        assert not np.allclose(g["wrong"], g["ref"], atol=1e-3)  # without the signs it is another robot
        pin_user = pm.pinocchio(cfg)
        assert np.allclose(bias(pin_user, q, np.zeros(6)), g["ref"], rtol=1e-9, atol=1e-9)
        assert np.allclose(mass_matrix(pin_user, q), mass_matrix(ref.pinocchio(ref_cfg), q), rtol=1e-9)
    for j in JOINTS:
        ja, jb = ref.mj.jnt_range[mujoco.mj_name2id(ref.mj, mujoco.mjtObj.mjOBJ_JOINT, j)], \
            pm.mj.jnt_range[mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_JOINT, j)]
        assert np.allclose(ja, jb, atol=1e-12), j


def test_bad_signs():
    um = {"path": str(URDF), "joints": {j: j for j in JOINTS}}
    with pytest.raises(ExowalkError, match=r"signs.*1 or -1"):
        config_from_dict({"plant": {"user_model": {**um, "signs": {"lhp": 2}}}})
    with pytest.raises(ExowalkError, match=r"signs.*unknown exowalk joint"):
        config_from_dict({"plant": {"user_model": {**um, "signs": {"lap": -1}}}})


def test_minus_one_on_an_mjcf_is_refused(tmp_path):
    from exowalk.model import to_mjcf

    p = tmp_path / "exo.xml"
    p.write_text(to_mjcf(describe(ExowalkConfig())))
    cfg = config_from_dict({"plant": {"user_model": {"path": str(p), "joints": {j: j for j in JOINTS},
                                                     "signs": {"lkp": -1}}}})
    with pytest.raises(ExowalkError, match=r"signs.*URDF"):
        plant_model(cfg)


def _run(args):
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 0, args


@pytest.mark.slow
def test_export_plan_simulate_compare_on_my_exo(tmp_path, cfg):
    """docs/own-exoskeleton.md's path on a short horizon."""
    c = ["--config", str(TOML)]
    # export: the model as the simulator compiles it (signs applied, the drive's armature)
    _run(["model", "export", "--format", "mjcf", "--out", str(tmp_path / "my_exo.xml"), *c])
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "my_exo.xml"))
    pm = plant_model(cfg)
    assert m.nv == 6 and m.body_mass.sum() == pytest.approx(_urdf_mass(URDF), rel=1e-9)
    assert np.allclose(m.jnt_axis, pm.mj.jnt_axis) and np.allclose(m.dof_armature, pm.mj.dof_armature)
    assert m.opt.timestep == cfg.plant.timestep
    # tune: the ARC's model design for this plant; the tuned TOML builds the same controller
    _run(["tune", *c, "--out", str(tmp_path / "tuned.toml")])
    tuned = load_config(tmp_path / "tuned.toml")
    assert tuned.control.arc.design == "model" and Path(tuned.plant.user_model.path) == URDF
    assert tuned.plant.user_model.signs == cfg.plant.user_model.signs
    c = ["--config", str(tmp_path / "tuned.toml")]
    _run(["plan", "--out", str(tmp_path / "plan"), "--no-figures", *c])
    meta = json.loads((tmp_path / "plan" / "plan.json").read_text())
    assert meta["geometry"]["thigh_length"] == 0.40
    _run(["simulate", "--controller", "pd", "--duration", "2", "--no-figures", "--out", str(tmp_path / "pd"), *c])
    met = json.loads((tmp_path / "pd" / "metrics.json").read_text())
    assert all(np.isfinite(v["rmse_deg"]) and v["rmse_deg"] < 10 for v in met["joints"].values())
    _run(["compare", "--controllers", "pd,arc", "--duration", "2", "--no-figures", "--logs", "none",
          "--out", str(tmp_path / "compare"), *c])
    tab = pd.read_csv(tmp_path / "compare" / "comparison.csv")
    assert len(tab) == 12 and np.isfinite(tab["rmse_deg"]).all()


def test_the_doc_walks_the_same_commands():
    doc = (Path(__file__).resolve().parents[1] / "docs" / "own-exoskeleton.md").read_text()
    for cmd in ("exowalk model export", "exowalk tune", "exowalk plan", "exowalk simulate", "exowalk compare"):
        assert re.search(rf"{cmd} .*--config examples/my_exo/my_exo.toml", doc), cmd


def test_a_urdf_mujoco_rejects_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.urdf"
    bad.write_text(URDF.read_text().replace('<parent link="left_thigh"/>', '<parent link="nope"/>'))
    toml = tmp_path / "bad.toml"
    toml.write_text(TOML.read_text().replace('path = "my_exo.urdf"', f'path = "{bad}"'))
    with pytest.raises(SystemExit) as e:
        main(["model", "export", "--format", "mjcf", "--out", str(tmp_path / "x.xml"), "--config", str(toml)])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "plant.user_model.path: MuJoCo rejected bad.urdf" in err
