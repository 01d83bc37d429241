"""The methods registry's weights: a method runs the shipped networks unless a weight set names a
lab's own, and a named file that is not there is one clear line."""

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
