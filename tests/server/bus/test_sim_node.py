"""The simulator node: garbage on every command key, velocity limits, services."""

import itertools
import subprocess
import sys
import time

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.dh import PSM_LND_DH
from houston.core.errors import ConfigError
from houston.server.bus import ros_convert as rc
from houston.server.bus.arm import BusArm
from houston.server.bus.cdr import decode, msg_class
from houston.server.bus.connection import BusConnection
from houston.server.bus.keys import ARM_KEYS, Direction
from houston.server.bus.sim_control import BusSimControl
from houston.server.bus.zenoh_session import client_bus, open_session

pytestmark = pytest.mark.bus

NODE_ARGS = ("--camera-scale", "0.2", "--realtime-factor", "4")
BENCH = load_bench_config()
JOINTS = ("outer_yaw", "outer_pitch", "outer_insertion", "outer_roll", "outer_wrist_pitch", "outer_wrist_yaw")


@pytest.fixture
def bus(sim_node):
    node = sim_node(*NODE_ARGS)
    bus = client_bus(node.endpoint)
    session = open_session(bus)
    connection = BusConnection(session, bus)
    arms = {name: BusArm(connection, name, BENCH) for name in ("PSM1", "PSM2")}
    assert all(arm.wait_connected(30) for arm in arms.values())
    yield node, connection, arms
    session.close()


def garbage_for(key_name: str, arm: BusArm) -> list:
    """Payloads that must all be dropped by the node on command key `key_name`."""
    home = arm.setpoint_jp()
    nan = home.copy()
    nan[1] = np.nan
    out_of_limits = home.copy()
    out_of_limits[2] = 0.5
    jump = home.copy()
    jump[0] += 0.4
    payloads = [b"", b"\x00\x01\x00\x00", b"definitely not CDR", bytes(range(200))]
    if key_name.endswith("state_command"):
        StringStamped = msg_class("crtk_msgs/msg/StringStamped")
        return [*payloads, StringStamped(header=rc.header(0.0), string="self-destruct")]
    if key_name.endswith("_cp"):
        outside = arm.measured_cp()
        outside[2, 3] += 0.5
        bad_quat = rc.pose_stamped_msg(arm.measured_cp(), 0.0, "world")
        bad_quat.pose.orientation.w = 5.0
        return [
            *payloads,
            rc.joint_state_msg(JOINTS, home, 0.0),  # wrong type
            rc.pose_stamped_msg(outside, 0.0, "world"),
            rc.pose_stamped_msg(arm.measured_cp(), 0.0, "mars"),
            bad_quat,
        ]
    if "/jaw/" in key_name:
        return [
            *payloads,
            rc.joint_state_msg(("jaw",), np.array([np.inf]), 0.0),
            rc.joint_state_msg(("jaw",), np.array([9.0]), 0.0),
        ]
    bad = [*payloads, rc.pose_stamped_msg(np.eye(4), 0.0, "world")]
    bad += [rc.joint_state_msg(JOINTS, q, 0.0) for q in (nan, out_of_limits)]
    bad.append(rc.joint_state_msg(JOINTS[:3], home[:3], 0.0))
    if key_name.endswith("servo_jp"):
        bad.append(rc.joint_state_msg(JOINTS, jump, 0.0))
    return bad


def test_garbage_on_every_command_key_is_dropped_counted_and_harmless(bus):
    _, connection, arms = bus
    sim = BusSimControl(connection, list(arms.values()))
    expected: dict[str, int] = {}
    before = {name: arm.setpoint_jp() for name, arm in arms.items()}
    for name, arm in arms.items():
        for key in ARM_KEYS:
            if key.direction is not Direction.TO_ROBOT:
                continue
            concrete = key.for_arm(name)
            for payload in garbage_for(concrete, arm):
                if isinstance(payload, bytes):
                    connection.session.put(connection.bus.key(concrete), payload)
                else:
                    connection.publish(concrete, payload)
                expected[concrete] = expected.get(concrete, 0) + 1
    deadline = time.monotonic() + 10
    counts = {}
    while time.monotonic() < deadline:
        counts = sim.diagnostics()
        if all(counts.get(k, (0, 0))[1] >= n for k, n in expected.items()):
            break
        time.sleep(0.1)
    for key, n in expected.items():
        assert counts.get(key, (0, 0)) == (0, n), key
    for name, arm in arms.items():
        np.testing.assert_array_equal(arm.setpoint_jp(), before[name])
        assert connection.fresh(f"{name}/measured_js")
    target = arms["PSM1"].setpoint_jp()
    target[0] += 0.02
    assert arms["PSM1"].move_jp(target).accepted and arms["PSM1"].wait(10)


def test_a_flood_of_servo_commands_cannot_beat_the_velocity_limit(bus):
    _, connection, arms = bus
    arm = arms["PSM2"]
    home = arm.setpoint_jp()
    samples = []
    key = "PSM2/setpoint_js"
    seq = connection.seq(key)
    for i in range(150):
        q = home.copy()
        q[0] += 0.045 if i % 2 else -0.045
        q[3] += 0.25 if i % 2 else -0.25
        connection.publish("PSM2/servo_jp", rc.joint_state_msg(JOINTS, q, 0.0))
        sample = connection.wait_sample(key, seq, 1.0)
        if sample is not None:
            seq = sample[2]
            msg = decode(sample[0], "sensor_msgs/msg/JointState")
            samples.append((rc.stamp_s(msg.header), np.asarray(msg.position)))
        time.sleep(0.002)
    limit = np.array([j.velocity_limit for j in PSM_LND_DH])
    moved = False
    for (t0, q0), (t1, q1) in itertools.pairwise(samples):
        if t1 > t0:
            speed = np.abs(q1 - q0) / (t1 - t0)
            assert np.all(speed <= limit * 1.01 + 1e-6), (speed, t1 - t0)
            moved |= bool(np.any(np.abs(q1 - q0) > 1e-4))
    assert moved


def test_reset_and_ground_truth_services(bus):
    _, connection, arms = bus
    sim = BusSimControl(connection, list(arms.values()))
    sim.reset(12, needle_id=2, seed=4, giver="PSM2")
    truth = sim.ground_truth()
    assert truth.holders == ("PSM2",) and truth.config_id == 12 and truth.needle_id == 2
    with pytest.raises(ConfigError, match="configuration id 99 is unknown"):
        sim.reset(99)
    with pytest.raises(ConfigError, match="giver"):
        sim.reset(1, giver="ECM")
    t0 = sim.sim_time_s()
    sim.settle(0.5)
    assert sim.sim_time_s() >= t0 + 0.5


def test_robot_check_reports_both_arms(bus):
    node, _, _ = bus
    result = subprocess.run(
        [sys.executable, "-m", "houston.server.cli", "robot", "--connect", node.endpoint],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    assert "PSM1: ENABLED" in result.stdout and "PSM2: ENABLED" in result.stdout


def test_the_plate_service_puts_the_plate_in_the_jaws_and_takes_it_away(bus):
    from houston.core.calibration_target import CharucoTarget
    from houston.server.bus.camera import BusCamera

    _, connection, arms = bus
    sim = BusSimControl(connection, list(arms.values()))
    camera = BusCamera(connection, "stereo_left", BENCH, rendered=True)
    try:
        before = camera.read().rgb.astype(int)
        sim.hold_plate("PSM1", CharucoTarget())
        held = camera.read().rgb.astype(int)  # drawn by the render workers
        sim.release_plate()
        after = camera.read().rgb.astype(int)
        assert (np.abs(held - before).max(axis=2) > 40).sum() > 20
        assert (np.abs(after - before).max(axis=2) > 40).sum() < 5
        with pytest.raises(ConfigError, match="unknown arm"):
            sim.hold_plate("ECM", CharucoTarget())
    finally:
        camera.close()


@pytest.mark.slow
def test_calibrate_over_the_bus_registers_an_arm(sim_node, tmp_path):
    from houston.core.transforms import inv_T

    node = sim_node("--realtime-factor", "4")
    out = tmp_path / "registered.toml"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "houston.server.cli",
            "calibrate",
            "--out",
            str(out),
            "--arm",
            "PSM2",
            "--poses",
            "8",
            "--connect",
            node.endpoint,
            "--write-worse",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    # The shipped bench file is the node's own: on held-out poses a refitted one is no better.
    assert "stereo/PSM2: the new file is NOT better than the bench file" in done.stdout
    assert "stereo/PSM2: 8 poses kept" in done.stdout or "stereo/PSM2: 7 poses kept" in done.stdout
    registered = load_bench_config(out)
    seen = inv_T(registered.stereo.T_world_camera) @ registered.arm("PSM2").T_world_base
    shipped = inv_T(BENCH.stereo.T_world_camera) @ BENCH.arm("PSM2").T_world_base
    # The node's cable error leaves the base some mm off (docs/calibration.md), never centimetres.
    assert np.linalg.norm(seen[:3, 3] - shipped[:3, 3]) < 0.02
    assert registered.arm("PSM1") == BENCH.arm("PSM1")


@pytest.mark.slow
def test_calibrate_over_the_bus_fits_a_joint_correction(sim_node, tmp_path):
    from houston.core.joint_correction import JointCorrections, correction_path_beside

    node = sim_node("--realtime-factor", "4")
    out = tmp_path / "lab.toml"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "houston.server.cli",
            "calibrate",
            "--out",
            str(out),
            "--arm",
            "PSM1",
            "--correction",
            "--correction-poses",
            "20",
            "--correction-degrees",
            "1",
            "--correction-folds",
            "3",
            "--keep-bases",
            "--write-worse",
            "--connect",
            node.endpoint,
        ],
        capture_output=True,
        text=True,
        timeout=400,
    )
    assert done.returncode == 0, done.stderr
    assert "stereo/PSM1: held out (each pose fitted without it)" in done.stdout
    # Over the bus there is no truth to score against.
    assert "against the simulator's truth" not in done.stdout
    psm1 = JointCorrections.load(correction_path_beside(out)).arms["PSM1"]
    np.testing.assert_allclose(psm1.T_world_base, BENCH.arm("PSM1").T_world_base, atol=1e-9)
    assert len(psm1.support) >= 10


@pytest.mark.slow
def test_a_node_started_for_a_console_stops_when_the_console_is_killed_outright():
    """SIGKILL leaves a console no way to stop its node: the node sees its parent gone and stops
    (an orphan node kept a core busy after a killed test)."""
    import os
    import signal

    from tests.conftest import free_port

    parent = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import time\n"
            "from houston.server.bus.local_rig import start_sim_node\n"
            f"node = start_sim_node('tcp/127.0.0.1:{free_port()}')\n"
            "print(node.pid, flush=True)\n"
            "time.sleep(120)\n",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    node_pid = int(parent.stdout.readline())
    time.sleep(3.0)  # the node is up and serving
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait(10)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        try:
            os.kill(node_pid, 0)
        except ProcessLookupError:
            break
        if open(f"/proc/{node_pid}/stat").read().split()[2] == "Z":
            break  # exited, waiting to be reaped by init
        time.sleep(0.2)
    else:
        os.kill(node_pid, signal.SIGKILL)
        pytest.fail("the node outlived its killed parent by 20 s")
