"""The bus client against a simulator node in another process."""

import signal
import time

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.errors import BusUnavailable, HoustonError
from houston.core.interfaces import Arm, Camera, OperatingState
from houston.core.rig import Rig
from houston.core.transforms import make_T
from houston.server.bus.arm import bus_arm
from houston.server.bus.camera import BusCamera
from houston.server.bus.connection import BusConnection
from houston.server.bus.sim_control import BusSimControl
from houston.server.bus.zenoh_session import client_bus, open_session
from houston.server.datasets.open_loop_handover import open_loop_handover
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld

pytestmark = pytest.mark.bus

NODE_ARGS = ("--camera-scale", "0.2", "--realtime-factor", "4", "--camera-rate-hz", "20")
BENCH = load_bench_config()


@pytest.fixture
def client():
    sessions = []

    def connect(node):
        bus = client_bus(node.endpoint)
        session = open_session(bus)
        sessions.append(session)
        connection = BusConnection(session, bus)
        arms = {name: bus_arm(connection, name, BENCH) for name in ("PSM1", "PSM2")}
        assert all(arm.wait_connected(30) for arm in arms.values()), "node did not come up"
        return connection, arms

    yield connect
    for session in sessions:
        session.close()


def wait_for(predicate, timeout_s):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return time.monotonic()
        time.sleep(0.01)
    return None


def test_client_moves_an_arm_and_sees_it_in_measured_cp_and_the_image(sim_node, client):
    connection, arms = client(sim_node(*NODE_ARGS))
    arm = arms["PSM2"]
    assert isinstance(arm, Arm)
    camera = BusCamera(connection, "stereo_left", BENCH)
    assert isinstance(camera, Camera)
    before = camera.read().rgb
    assert camera.info.width == before.shape[1]
    start = arm.measured_cp()
    target = start @ make_T(p=np.array([0.0, 0.0, -0.02]))
    assert arm.move_cp(target).accepted
    assert arm.wait(10)
    np.testing.assert_allclose(arm.measured_cp()[:3, 3], target[:3, 3], atol=5e-4)
    # A streamed frame may have been rendered while the arm still moved (a loaded machine
    # publishes it late); one of the next few shows the arm where it stopped.
    changed = [np.any(before != camera.read().rgb, axis=-1).sum() for _ in range(5)]
    assert max(changed) > 20


def test_killed_node_is_noticed_and_a_restarted_one_picked_up(sim_node, client):
    node = sim_node(*NODE_ARGS)
    _, arms = client(node)
    arm = arms["PSM1"]
    node.signal(signal.SIGKILL)
    # how soon is `houston bench deadlines`'s to say
    assert wait_for(lambda: arm.operating_state() is OperatingState.DISABLED, 30.0) is not None
    assert not arm.move_jp(arm.setpoint_jp()).accepted
    node.proc.wait(5)
    node.start()
    assert wait_for(lambda: arm.operating_state() is OperatingState.ENABLED, 30.0) is not None
    assert arm.move_jp(arm.setpoint_jp()).accepted


def test_hung_node_is_noticed_and_picked_up_when_it_goes_on(sim_node, client):
    node = sim_node(*NODE_ARGS)
    _, arms = client(node)
    arm = arms["PSM2"]
    node.signal(signal.SIGSTOP)
    assert wait_for(lambda: arm.operating_state() is OperatingState.DISABLED, 30.0) is not None
    node.signal(signal.SIGCONT)
    assert wait_for(lambda: arm.operating_state() is OperatingState.ENABLED, 10.0) is not None


def test_same_handover_in_process_and_over_the_bus(sim_node, client):
    connection, arms = client(sim_node(*NODE_ARGS))
    bus_rig = Rig(arms, {}, BENCH, sim=BusSimControl(connection, list(arms.values())))
    local_rig = sim_rig(SimWorld(BENCH))
    for config_id, giver, seed in ((4, "PSM1", 2), (0, "PSM1", 0)):
        remote = open_loop_handover(bus_rig, config_id, giver, seed=seed)
        local = open_loop_handover(local_rig, config_id, giver, seed=seed)
        assert remote.success == local.success, (remote, local)
        # Encoder noise is drawn per published sample, so the two paths read different noise.
        assert remote.lateral_error_mm == pytest.approx(local.lateral_error_mm, abs=0.3)
        assert remote.reason == local.reason


def test_garbled_state_is_a_fault_not_a_crash():
    from houston.server.bus import ros_convert as rc
    from houston.server.bus.cdr import encode
    from houston.server.bus.zenoh_session import node_bus
    from tests.conftest import free_port

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    robot = open_session(node_bus(endpoint))
    bus = client_bus(endpoint)
    session = open_session(bus)
    try:
        connection = BusConnection(session, bus, expect_sim_token=False)
        arm = bus_arm(connection, "PSM1", BENCH)
        time.sleep(0.5)
        joints = encode(rc.joint_state_msg(tuple("abcdef"), np.zeros(6), 0.0))
        assert wait_for(
            lambda: robot.put("PSM1/measured_js", joints) or connection.fresh("PSM1/measured_js"), 5
        )
        robot.put("PSM1/operating_state", b"\x00\x01\x00\x00" + bytes(12))
        assert wait_for(lambda: arm.operating_state() is OperatingState.FAULT, 5) is not None
        with pytest.raises(BusUnavailable, match="no PSM1/setpoint_js"):
            arm.setpoint_jp()
    finally:
        session.close()
        robot.close()


@pytest.mark.slow
def test_the_stereo_cameras_own_depth_reads_as_a_depth_camera(sim_node, client):
    from houston.core.interfaces import DepthCamera, Roi
    from houston.server.bus.camera import BusDepthCamera

    # full resolution: the matcher's disparity range is set for the real camera's pixels
    connection, _ = client(sim_node("--realtime-factor", "4", "--camera-rate-hz", "5"))
    left = BusCamera(connection, "stereo_left", BENCH)
    depth = BusDepthCamera(connection, left)
    assert isinstance(depth, DepthCamera)
    info = left.info
    roi = Roi(info.width // 4, info.height // 4, info.width // 2, info.height // 2)
    image = depth.read_depth(roi)
    assert image.depth_m.shape == (roi.height, roi.width) and image.roi == roi
    valid = image.depth_m[np.isfinite(image.depth_m)]
    assert valid.size > 0 and np.all((valid > 0.05) & (valid < 2.0))  # the drape, tens of cm away
    with pytest.raises(HoustonError, match="outside"):
        depth.read_depth(Roi(info.width - 5, 0, 10, 10))
    depth.close()


def test_a_simulator_camera_reads_just_its_window_rendered_now(sim_node, client):
    from houston.core.interfaces import Roi

    connection, _ = client(sim_node(*NODE_ARGS))
    camera = BusCamera(connection, "stereo_left", BENCH, rendered=True)
    info = camera.info
    roi = Roi(info.width // 4, info.height // 4, info.width // 3, info.height // 3)
    window = camera.read(roi)
    assert window.rgb.shape == (roi.height, roi.width, 3) and window.roi == roi
    whole = camera.read()
    crop = whole.rgb[roi.v0 : roi.v0 + roi.height, roi.u0 : roi.u0 + roi.width].astype(int)
    assert np.abs(crop - window.rgb.astype(int)).mean() < 3  # the same scene, rendered as a window
    assert not connection.fresh("stereo/left/image_raw")  # no stream was asked for
    with pytest.raises(HoustonError, match="outside"):
        camera.read(Roi(info.width - 5, 0, 10, 10))
