"""Mask clean-up: speckle goes, wire stays, whatever its shape."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.perception.mask_cleanup import drop_small_components


def test_small_regions_go_and_a_thin_diagonal_arc_stays():
    mask = np.zeros((60, 80), bool)
    for i in range(40):  # a 1 px wide diagonal: 8-connected, one region
        mask[10 + i, 20 + i] = True
    mask[5, 5] = mask[50, 70] = mask[51, 70] = True  # speckle of 1 and 2 px
    kept = drop_small_components(mask, 12)
    assert kept.sum() == 40 and not kept[5, 5] and not kept[50, 70]
    assert (drop_small_components(mask, 1) == mask).all()
    assert (drop_small_components(mask, 0) == mask).all()
    assert not drop_small_components(mask, 41).any()
    assert not drop_small_components(np.zeros((4, 4), bool), 12).any()


def test_a_negative_size_is_refused():
    with pytest.raises(ConfigError, match="min_pixels"):
        drop_small_components(np.zeros((4, 4), bool), -1)
