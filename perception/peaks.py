"""Row peaks of a segmentation mask: one point per run of needle pixels on each image row.

The distance transform labels each pixel with its distance to the nearest background pixel;
along a row, the run's maximum sits near the centre of the wire's cross-section. Plateaus
(common for 2-4 px wide wires) give the mean of the tied positions.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["distance_transform", "row_peaks"]


def distance_transform(mask: np.ndarray) -> np.ndarray:
    """(H, W) float32 distance (px) of each mask pixel to the nearest background pixel."""
    return cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5)


def row_peaks(mask: np.ndarray, dt: np.ndarray | None = None) -> np.ndarray:
    """Peaks (K, 2) as (u, v) pixels, v integer rows, u sub-pixel, one per run of mask pixels."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return np.zeros((0, 2))
    dt = distance_transform(mask) if dt is None else dt
    h, w = mask.shape
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    edges = np.diff(padded, axis=1)
    rows_s, starts = np.nonzero(edges == 1)
    _, ends = np.nonzero(edges == -1)  # exclusive; row-major order matches the starts
    lengths = ends - starts
    run_of_pixel = np.repeat(np.arange(len(starts)), lengths)
    cols = (
        np.concatenate([np.arange(s, e) for s, e in zip(starts, ends, strict=True)])
        if len(starts)
        else np.zeros(0, int)
    )
    rows = np.repeat(rows_s, lengths)
    values = dt[rows, cols]
    run_max = np.zeros(len(starts))
    np.maximum.at(run_max, run_of_pixel, values)
    at_max = values >= run_max[run_of_pixel] - 1e-6
    count = np.bincount(run_of_pixel[at_max], minlength=len(starts))
    u = np.bincount(run_of_pixel[at_max], weights=cols[at_max], minlength=len(starts)) / np.maximum(count, 1)
    return np.column_stack([u, rows_s.astype(float)])
