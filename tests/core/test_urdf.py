"""The generated URDF: pinocchio and pybullet load the same model and agree on the tool tip."""

import xml.etree.ElementTree as ET

import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient

from houston.core.dh import PSM_LND_DH
from houston.core.psm import PsmKinematics
from houston.core.urdf import TOOL_TIP_LINK, psm_urdf, psm_urdf_path


def test_urdf_joints_and_limits_come_from_the_dh_table():
    root = ET.fromstring(psm_urdf())
    joints = {j.get("name"): j for j in root.iter("joint")}
    for dh in PSM_LND_DH:
        limit = joints[dh.name].find("limit")
        assert float(limit.get("lower")) == dh.lower
        assert float(limit.get("upper")) == dh.upper
        assert joints[dh.name].get("type") == dh.joint_type.value
    assert {"jaw_1", "jaw_2", "tool_tip"} <= set(joints)


def test_urdf_file_is_cached_by_content():
    assert psm_urdf_path() == psm_urdf_path()
    assert psm_urdf_path().read_text() == psm_urdf()


@pytest.fixture(scope="module")
def bullet():
    client = BulletClient(connection_mode=pybullet.DIRECT)
    yield client
    client.disconnect()


def test_pybullet_and_pinocchio_agree_on_the_tool_tip(bullet):
    uid = bullet.loadURDF(str(psm_urdf_path()), useFixedBase=True)
    index = {bullet.getJointInfo(uid, j)[1].decode(): j for j in range(bullet.getNumJoints(uid))}
    tip = next(
        j
        for j in range(bullet.getNumJoints(uid))
        if bullet.getJointInfo(uid, j)[12].decode() == TOOL_TIP_LINK
    )
    kin = PsmKinematics()
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = kin.lower + (kin.upper - kin.lower) * rng.random(6)
        for name, value in zip((j.name for j in PSM_LND_DH), q, strict=True):
            bullet.resetJointState(uid, index[name], float(value))
        pos, quat = bullet.getLinkState(uid, tip, computeForwardKinematics=True)[4:6]
        T = kin.forward(q)
        np.testing.assert_allclose(pos, T[:3, 3], atol=1e-6)
        R = np.array(bullet.getMatrixFromQuaternion(quat)).reshape(3, 3)
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-6)
