"""``exowalk export``: the MCAP file and the rosbag2 folder read back (with the library that
wrote them) to the log's values, the plan's points and the safety events."""

import json

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("mcap_ros2")
pytest.importorskip("rosbags")

from exowalk.cli import main
from exowalk.config import ExowalkConfig
from exowalk.joints import JOINTS
from exowalk.planning import plan_gait, write_plan

EVENTS = [{"cycle": 113, "t": 0.113, "reason": "tracking_error", "joint": "lhr", "value": 0.0005041,
           "limit": 0.0005, "state": "damping"},
          {"cycle": 250, "t": 0.25, "reason": "damp_time_elapsed", "joint": "", "value": 0.5, "limit": 0.5,
           "state": "off"}]


def cli(*args):
    with pytest.raises(SystemExit) as e:
        main(list(args))
    return e.value.code


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    assert cli("simulate", "--controller", "arc", "--duration", "0.3", "--no-figures", "--out", str(d)) == 0
    (d / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in EVENTS) + '{"cut by kill')
    return d


def read_mcap(path, topics=None):
    """Decoded (schema, channel, message, ros_msg) of an MCAP file, with mcap-ros2-support."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        yield from make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=topics)


def check_messages(msgs, log: pd.DataFrame):
    """msgs: {topic: [(log_time_ns, decoded message), ...]}"""
    n = len(log)
    states, cmds, refs = msgs["/joint_states"], msgs["/joint_commands"], msgs["/joint_reference"]
    assert len(states) == len(cmds) == len(refs) == n
    for k in (0, n // 2, n - 1):
        ns, m = states[k]
        assert list(m.name) == list(JOINTS)
        assert ns == round(log.t[k] * 1e9) and m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == ns
        for field, p in (("position", "q"), ("velocity", "dq"), ("effort", "tau")):
            assert np.array_equal(np.asarray(getattr(m, field)), log[[f"{p}_{j}" for j in JOINTS]].to_numpy()[k])
        assert np.array_equal(np.asarray(cmds[k][1].effort), log[[f"tau_cmd_{j}" for j in JOINTS]].to_numpy()[k])
        assert len(cmds[k][1].position) == 0
        assert np.array_equal(np.asarray(refs[k][1].position), log[[f"qd_{j}" for j in JOINTS]].to_numpy()[k])
    (_, traj), = msgs["/joint_trajectory"]
    assert list(traj.joint_names) == list(JOINTS) and len(traj.points) == n
    p = traj.points[-1]
    assert np.array_equal(np.asarray(p.velocities), log[[f"dqd_{j}" for j in JOINTS]].to_numpy()[-1])
    assert p.time_from_start.sec * 10**9 + p.time_from_start.nanosec == round((log.t.iloc[-1] - log.t[0]) * 1e9)
    diags = msgs["/diagnostics"]
    assert len(diags) == 2  # the cut last line is skipped
    for (ns, d), ev in zip(diags, EVENTS):
        (st,) = d.status
        assert ns == round(ev["t"] * 1e9) and st.level == 2 and st.message == ev["reason"]
        assert st.hardware_id == ev["joint"]
        kv = {v.key: v.value for v in st.values}
        assert float(kv["value"]) == ev["value"] and kv["state"] == ev["state"]


def test_mcap_reads_back_to_the_log(sim_dir, tmp_path):
    out = tmp_path / "walk.mcap"
    assert cli("export", str(sim_dir), "--format", "mcap", "--out", str(out)) == 0
    msgs: dict = {}
    for schema, channel, message, ros_msg in read_mcap(out):
        assert schema.name in {"sensor_msgs/msg/JointState", "trajectory_msgs/msg/JointTrajectory",
                               "diagnostic_msgs/msg/DiagnosticArray"}
        msgs.setdefault(channel.topic, []).append((message.log_time, ros_msg))
    check_messages(msgs, pd.read_csv(sim_dir / "log.csv"))


def test_rosbag2_reads_back_to_the_log(sim_dir, tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    out = tmp_path / "walk_bag"
    for _ in range(2):  # a second export replaces the bag
        assert cli("export", str(sim_dir), "--format", "rosbag2", "--out", str(out)) == 0
    msgs: dict = {}
    with Reader(out) as r:
        for conn, ns, raw in r.messages():
            msgs.setdefault(conn.topic, []).append((ns, ts.deserialize_cdr(raw, conn.msgtype)))
    check_messages(msgs, pd.read_csv(sim_dir / "log.csv"))


def test_plan_folder_exports_the_planned_trajectory(tmp_path):
    plan = tmp_path / "plan"
    write_plan(plan_gait(ExowalkConfig()), plan)
    out = tmp_path / "plan.mcap"
    assert cli("export", str(plan), "--out", str(out)) == 0
    tr = pd.read_csv(plan / "trajectory.csv")
    (traj,) = [m[3] for m in read_mcap(out, topics=["/joint_trajectory"])]
    assert len(traj.points) == len(tr)
    k = len(tr) // 3
    assert np.array_equal(np.asarray(traj.points[k].positions), tr[[f"q_{j}" for j in JOINTS]].to_numpy()[k])
    assert np.array_equal(np.asarray(traj.points[k].accelerations), tr[[f"ddq_{j}" for j in JOINTS]].to_numpy()[k])


def test_bad_folder_and_format_are_one_line_exit_2(tmp_path, capsys):
    assert cli("export", str(tmp_path), "--out", str(tmp_path / "x.mcap")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds no log.csv" in err
    assert cli("export", str(tmp_path), "--format", "bag", "--out", str(tmp_path / "x")) == 2
    assert "--format" in capsys.readouterr().err


def test_run_log_is_stamped_with_its_wall_time(sim_dir, tmp_path):
    """An `exowalk run` folder: the stamps are the log's UNIX wall_time, not its t."""
    log = pd.read_csv(sim_dir / "log.csv")
    run = tmp_path / "run"
    run.mkdir()
    keep = ["t"] + [f"{p}_{j}" for p in ("q", "dq", "qd", "dqd", "tau_cmd", "tau") for j in JOINTS]
    df = log[keep].copy()
    df.insert(0, "wall_time", 1.8e9 + df["t"] + 0.25)
    df.insert(0, "phase", "gait")
    df.to_csv(run / "log.csv", index=False)
    out = tmp_path / "run.mcap"
    assert cli("export", str(run), "--out", str(out)) == 0
    states = [(m[2].log_time, m[3]) for m in read_mcap(out, topics=["/joint_states"])]
    assert len(states) == len(df)
    ns, msg = states[7]
    assert ns == round(df.wall_time[7] * 1e9) and msg.header.stamp.sec == int(df.wall_time[7])
    assert np.array_equal(np.asarray(msg.position), df[[f"q_{j}" for j in JOINTS]].to_numpy()[7])
