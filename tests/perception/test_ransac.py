"""RANSAC circle of known radius: recovers random circles among 30% outliers."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.perception.ransac import RansacConfig, circle_distances, fit_circle


def random_circle(rng, n=200, radius=0.0125, arc=3 * np.pi / 4, noise=0.0002, outlier_fraction=0.3):
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    a = np.cross(normal, [1.0, 0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    center = rng.uniform(-0.05, 0.05, 3) + np.array([0, 0, 0.2])
    t = rng.uniform(0, arc, n)
    pts = (
        center + radius * (np.cos(t)[:, None] * a + np.sin(t)[:, None] * b) + rng.normal(size=(n, 3)) * noise
    )
    n_out = int(outlier_fraction / (1 - outlier_fraction) * n)
    outliers = center + rng.uniform(-0.03, 0.03, (n_out, 3))
    cloud = np.vstack([pts, outliers])
    return cloud, center, normal, n


@pytest.mark.parametrize("seed", range(10))
def test_recovers_random_circles_with_30_percent_outliers(seed):
    rng = np.random.default_rng(seed)
    cloud, center, normal, n_true = random_circle(rng)
    fit = fit_circle(cloud, 0.0125, RansacConfig(seed=seed))
    assert fit is not None
    assert np.linalg.norm(fit.center - center) < 5e-4
    assert np.rad2deg(np.arccos(min(1.0, abs(fit.normal @ normal)))) < 2.0
    assert fit.inliers[:n_true].mean() > 0.9
    assert fit.inliers[n_true:].mean() < 0.1


def test_without_refinement_it_is_still_close():
    cloud, center, _, _ = random_circle(np.random.default_rng(42))
    fit = fit_circle(cloud, 0.0125, RansacConfig(refine=False))
    assert np.linalg.norm(fit.center - center) < 1.5e-3


def test_seeded_and_degenerate_inputs():
    cloud, *_ = random_circle(np.random.default_rng(3))
    a, b = fit_circle(cloud, 0.0125, RansacConfig(seed=1)), fit_circle(cloud, 0.0125, RansacConfig(seed=1))
    np.testing.assert_array_equal(a.center, b.center)
    assert fit_circle(cloud[:2], 0.0125) is None
    assert fit_circle(np.zeros((50, 3)), 0.0125) is None  # all points coincide
    with pytest.raises(ConfigError, match="iterations"):
        RansacConfig(iterations=0)


def test_circle_distance_is_zero_on_the_circle():
    center, normal, r = np.array([0.0, 0, 0.1]), np.array([0.0, 0, 1]), 0.01
    on = center + r * np.array([[1.0, 0, 0], [0, 1.0, 0]])
    np.testing.assert_allclose(circle_distances(on, center, normal, r), 0, atol=1e-12)
    assert circle_distances(center[None], center, normal, r)[0] == pytest.approx(r)
