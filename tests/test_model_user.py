"""A user's own URDF/MJCF with the six joints mapped by name; its bad inputs."""

import re

import mujoco
import numpy as np
import pytest

from exowalk.cli import main
from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS
from exowalk.model import describe, plant_model, to_mjcf, to_urdf
from exowalk.model.urdf import bias, mass_matrix

MAP = {j: f"user_{j}" for j in JOINTS}


def _renamed(text: str) -> str:
    for j in JOINTS:
        text = re.sub(rf'(joint(?:\s+name)?=")({j})"', rf'\1user_{j}"', text)
        text = text.replace(f'name="{j}"', f'name="user_{j}"')
    return text


def _write(tmp_path, kind="urdf", edit=lambda s: s):
    desc = describe(ExowalkConfig())
    text = to_urdf(desc) if kind == "urdf" else to_mjcf(desc)
    p = tmp_path / f"exo.{'urdf' if kind == 'urdf' else 'xml'}"
    p.write_text(edit(_renamed(text)))
    return p


@pytest.mark.parametrize("kind", ["urdf", "mjcf"])
def test_user_model_maps_joints(tmp_path, kind):
    path = _write(tmp_path, kind)
    cfg = config_from_dict({"plant": {"user_model": {"path": str(path), "joints": MAP}}})
    pm = plant_model(cfg)
    ref = plant_model(ExowalkConfig())
    q = np.array([0.3, 0.6, -0.2, 0.9, 0.1, -0.05])
    data = {}
    for name, p in (("user", pm), ("ref", ref)):
        d = data[name] = mujoco.MjData(p.mj)
        d.qpos[p.qpos_index] = q
        mujoco.mj_forward(p.mj, d)
    # same gravity torques in exowalk order, whatever the file's joint names
    g_ref = data["ref"].qfrc_bias[ref.dof_index]
    assert np.allclose(data["user"].qfrc_bias[pm.dof_index], g_ref, rtol=1e-9)
    pin = pm.pinocchio(cfg)
    assert np.allclose(bias(pin, q, np.zeros(6)), g_ref, rtol=1e-9)
    # the MJCF carries the armature, a URDF gets the configured drive's: M agrees in all three
    M, Mref = np.zeros((6, 6)), np.zeros((6, 6))
    mujoco.mj_fullM(pm.mj, data["user"], M)
    mujoco.mj_fullM(ref.mj, data["ref"], Mref)
    M = M[np.ix_(pm.dof_index, pm.dof_index)]
    assert np.allclose(M, Mref[np.ix_(ref.dof_index, ref.dof_index)], rtol=1e-9)
    assert np.allclose(M, mass_matrix(pin, q), rtol=1e-9)


def test_unknown_joint_name(tmp_path):
    path = _write(tmp_path)
    cfg = config_from_dict({"plant": {"user_model": {"path": str(path), "joints": {**MAP, "lkp": "kneee"}}}})
    with pytest.raises(ExowalkError, match=r"joints\.lkp.*'kneee'"):
        plant_model(cfg)


def test_missing_and_unknown_exowalk_joint():
    with pytest.raises(ExowalkError, match="missing joint"):
        config_from_dict({"plant": {"user_model": {"path": "x.urdf", "joints": {j: j for j in JOINTS[:5]}}}})
    with pytest.raises(ExowalkError, match="unknown exowalk joint"):
        config_from_dict({"plant": {"user_model": {"path": "x.urdf", "joints": {**MAP, "lap": "a"}}}})


def test_negative_mass_in_user_urdf(tmp_path):
    path = _write(tmp_path, edit=lambda s: s.replace('<mass value="', '<mass value="-', 2))
    cfg = config_from_dict({"plant": {"user_model": {"path": str(path), "joints": MAP}}})
    with pytest.raises(ExowalkError, match="negative mass"):
        plant_model(cfg)


def test_negative_inertia_in_user_mjcf(tmp_path):
    path = _write(tmp_path, "mjcf", edit=lambda s: s.replace('fullinertia="', 'fullinertia="-', 2))
    cfg = config_from_dict({"plant": {"user_model": {"path": str(path), "joints": MAP}}})
    with pytest.raises(ExowalkError, match="negative fullinertia"):
        plant_model(cfg)


def test_negative_exo_mass_in_config():
    with pytest.raises(ExowalkError, match="upper_leg_mass"):
        config_from_dict({"plant": {"exo": {"upper_leg_mass": -1.0}}})


def test_cli_export_and_user_model_error(tmp_path, capsys):
    out = tmp_path / "m.xml"
    with pytest.raises(SystemExit) as e:
        main(["model", "export", "--format", "mjcf", "--out", str(out)])
    assert e.value.code == 0 and mujoco.MjModel.from_xml_path(str(out)).nv == 6
    cfgf = tmp_path / "c.toml"
    cfgf.write_text(f'[plant.user_model]\npath = "{tmp_path / "nope.urdf"}"\n'
                    "joints = {" + ", ".join(f'{j} = "{j}"' for j in JOINTS) + "}\n")
    with pytest.raises(SystemExit) as e:
        main(["model", "export", "--format", "mjcf", "--out", str(out), "--config", str(cfgf)])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "Traceback" not in err
