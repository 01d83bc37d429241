"""Fixtures of the console's tests."""

from pathlib import Path

import numpy as np
import pytest

from houston.control.crops import AXES, CROPS
from houston.control.demos import DemoDataset


def write_tiny_demos(root: Path, arm: str, demos: int = 12, per_demo: int = 2) -> None:
    """A few labelled crops of `arm` per axis, of the real crops' sizes: a dark jaw left or right
    of a wire (the label: the way it must move)."""
    rng = np.random.default_rng(0)
    dataset = DemoDataset(root)
    for axis in AXES:
        spec = CROPS[axis]
        for demo in range(demos):
            for _ in range(per_demo):
                offset = int(rng.choice([-1, 1]) * rng.integers(6, 20))
                crop = np.full((spec.height, spec.width, 3), 200, np.uint8)
                if axis == "x":
                    crop[:, spec.width // 2 - 1 : spec.width // 2 + 1] = 40
                    crop[20:60, spec.width // 2 + offset - 3 : spec.width // 2 + offset + 3] = 90
                else:
                    crop[spec.height // 2 - 1 : spec.height // 2 + 1, :] = 40
                    crop[spec.height // 2 + offset - 3 : spec.height // 2 + offset + 3, 10:40] = 90
                dataset.append(
                    arm, axis, crop, -int(np.sign(offset)), "auto", demo=demo, offset_mm=0.1 * offset
                )


@pytest.fixture
def tiny_demos(tmp_path):
    """Factory: tiny demonstrations of an arm in tmp_path/demos; returns the folder."""

    def make(arm: str) -> Path:
        root = tmp_path / "demos"
        write_tiny_demos(root, arm)
        return root

    return make
