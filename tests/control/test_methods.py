"""The methods registry's weights: a method runs the shipped networks unless a weight set names a
lab's own, and a named file that is not there is one clear line."""

import numpy as np
import pytest

from houston.control.grasp_net import load_policy, shipped_policy
from houston.control.grasp_policy import LearnedCorrection
from houston.control.methods import METHODS, SHIPPED, WeightSet, build_controller, rgb_observer
from houston.core.errors import ConfigError
from houston.perception.segnet import NO_SIM_WEIGHTS, shipped_weights
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def rig():
    world = SimWorld(SimWorld().bench.with_camera_scale(0.25))
    yield sim_rig(world)
    world.close()


def test_a_weight_set_names_the_segmentation_each_method_runs(rig):
    other = shipped_weights(NO_SIM_WEIGHTS)  # any weights file but the default one
    shipped = rgb_observer(rig, 0.0125).estimator.segment.segmenter.path
    assert shipped == shipped_weights()
    chosen = rgb_observer(rig, 0.0125, WeightSet(segmentation=other)).estimator.segment.segmenter.path
    assert chosen == other
    no_sim = rgb_observer(rig, 0.0125, WeightSet(segmentation_no_sim=other), no_sim=True)
    assert no_sim.estimator.segment.segmenter.path == other
    observer = METHODS["houston"].observer(rig, 0.0125, WeightSet(segmentation=other))
    assert observer.estimator.segment.segmenter.path == other  # type: ignore[attr-defined]
    controller = build_controller(rig, "houston", 0.0125, weights=WeightSet(segmentation=other))
    inner = controller.observer
    while not hasattr(inner, "estimator"):  # the tracking and latency wrappers
        inner = inner.observer
    assert inner.estimator.segment.segmenter.path == other


def test_a_grasp_folder_gives_the_learned_methods_its_ensembles(rig, tmp_path):
    import shutil

    for arm in ("PSM1", "PSM2"):
        for axis in ("x", "y"):
            for suffix in (".pt", ".onnx", ".onnx.json", ".json"):
                source = shipped_policy(arm, axis).with_suffix("").with_name(f"grasp_{arm}_{axis}{suffix}")
                if source.exists():
                    shutil.copy(source, tmp_path / source.name)
    correction = LearnedCorrection.shipped(rig.cameras, folder=tmp_path)
    assert correction.policies[("PSM1", "x")] is load_policy(tmp_path, "PSM1", "x")
    assert correction.policies[("PSM1", "x")] is not load_policy(None, "PSM1", "x")
    assert METHODS["houston"].correction(rig.cameras, WeightSet(grasp=tmp_path)).policies[("PSM2", "y")] is (
        load_policy(tmp_path, "PSM2", "y")
    )
    assert SHIPPED == WeightSet()


def test_weights_that_are_not_there_are_named(tmp_path):
    with pytest.raises(ConfigError, match=r"--segmentation .* does not exist"):
        WeightSet(segmentation=tmp_path / "none.pt")
    with pytest.raises(ConfigError, match="--grasp"):
        WeightSet(grasp=tmp_path / "none")


def test_a_compensated_method_drives_its_arms_through_the_joint_correction(rig):
    from houston.core.corrected_arm import CorrectedArm

    for name in ("houston_compensated", "open_loop_compensated"):
        controller = build_controller(rig, name, 0.0125)
        assert all(isinstance(arm.inner, CorrectedArm) for arm in controller.arms.values()), name
        plain = build_controller(rig, name.removesuffix("_compensated"), 0.0125)
        assert not any(isinstance(arm.inner, CorrectedArm) for arm in plain.arms.values())
    # The corrected arm reports the joints where its correction puts them.
    arm = build_controller(rig, "open_loop_compensated", 0.0125).arms["PSM1"].inner
    assert isinstance(arm, CorrectedArm)
    raw = arm.inner.measured_jp()
    np.testing.assert_allclose(arm.measured_jp(), arm.correction.true_joints(raw, arm.direction))


def test_a_correction_fitted_with_another_base_is_one_clear_line(rig, tmp_path):
    from dataclasses import replace

    from houston.core.joint_correction import JointCorrections, shipped_correction_path
    from houston.core.transforms import make_T

    shipped = JointCorrections.load(shipped_correction_path())
    moved = {
        name: replace(c, T_world_base=make_T(p=np.array([0.0, 0.0, 0.005])) @ c.T_world_base)
        for name, c in shipped.arms.items()
    }
    path = tmp_path / "lab.correction.json"
    path.write_text(JointCorrections(moved).to_text())
    with pytest.raises(ConfigError, match="another base"):
        build_controller(rig, "houston_compensated", 0.0125, weights=WeightSet(correction=path))
    with pytest.raises(ConfigError, match="--correction"):
        WeightSet(correction=tmp_path / "none.json")
