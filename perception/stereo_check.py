"""A rectified stereo pair's sanity check, which refuses only what it is sure of.

In a rectified pair whose right camera sits a baseline to the right of the left one, every
scene point lies on the same row in both images (dy = 0) and further left in the right one
(dx <= 0, the disparity). A swapped pair shows the scene further right; an unrectified one
moves it across the rows.

The check is a model test on corners matched between the two images (ORB, each kept only if it
is clearly its partner's best match, so repeated texture, whose corners all look alike, gives
few, and each placed to a tenth of a pixel by correlating its patch), relative to the images'
principal points (windows cut from a pair, whose calibrations' cx differ by where each was cut,
are judged as the whole pair would be):

- the row offset the most matches agree on (within `ROW_TOLERANCE_PX`), found by trying each
  match's own dy as the hypothesis; a pair is refused as unrectified only if at least
  `MIN_AGREEING` matches agree on an offset beyond `MAX_ROW_SHIFT_PX` and the rectified
  hypothesis (dy = 0) has at most `MAX_RIVAL_SHARE` of their support;
- on the rows the matches agree on, the share of the matches that moved which sit further right
  in the right image; refused as swapped only if at least `MIN_AGREEING` of them do and they are
  `MIN_SWAP_SHARE` of those that moved.

Evidence short of that (a plain pair, a small overlap, a rival hypothesis nearly as strong)
passes with a warning saying why it could not be sure, as does a passing pair where many corners
agree on another row offset (`RIVAL_WARN_SHARE`)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from houston.core.errors import CalibrationError

__all__ = [
    "MAX_CORNERS",
    "MAX_DESCRIPTOR_BITS",
    "MAX_RIVAL_SHARE",
    "MAX_ROW_SHIFT_PX",
    "MAX_WRONG_WAY_PX",
    "MIN_AGREEING",
    "MIN_MATCHES",
    "MIN_SWAP_SHARE",
    "RATIO",
    "RIVAL_WARN_SHARE",
    "ROW_TOLERANCE_PX",
    "PairShift",
    "check_rectified_pair",
    "pair_shift",
]

# Fewer matches than this and the images are too plain (or too different) to tell anything.
MIN_MATCHES = 12
# Matches that must agree on a fault before the pair is refused for it.
MIN_AGREEING = 12
# Rows (px) within which a match agrees with a row offset; the most a rectified pair's rows
# may be off (px); the most a scene point may sit to the right in the right image (px).
ROW_TOLERANCE_PX = 1.0
MAX_ROW_SHIFT_PX = 2.0
MAX_WRONG_WAY_PX = 1.0
# A refusal for rows needs the rectified rows to have at most this share of the winner's support;
# one for a swap needs this share of the agreeing matches that moved (|dx| > MAX_WRONG_WAY_PX) to
# sit the wrong way: in rectified pairs on repeated drapes up to 28% of them do (mismatches one
# period off), in swapped ones at least 75% (docs/calibration.md).
MAX_RIVAL_SHARE = 0.25
MIN_SWAP_SHARE = 0.6
# A pair that passes is still warned about when a row offset beyond MAX_ROW_SHIFT_PX has this
# share of the rectified rows' support.
RIVAL_WARN_SHARE = 0.5
# Corners looked for in each image; the most a match's descriptors may differ (bits of 256); a
# match is kept if its distance is below RATIO times the second-best partner's (Lowe's test).
MAX_CORNERS = 1500
MAX_DESCRIPTOR_BITS = 48
RATIO = 0.8
_ORB_EDGE_PX = 15
# The FAST corner threshold (grey levels): below OpenCV's 20, so plain drapes still give corners.
FAST_THRESHOLD = 10
# Refinement: the patch's half side and how far it is searched around the ORB match (px), the
# least grey-level spread of a patch worth correlating, the least correlation of a match kept.
REFINE_PATCH_PX = 7
REFINE_SEARCH_PX = 4
MIN_PATCH_STD = 4.0
MIN_CORRELATION = 0.8


@dataclass(frozen=True)
class PairShift:
    """What the matched corners say about a pair (px, relative to the principal points): the row
    offset most of them agree on (`dy_px`, down), the median horizontal shift of those (`dx_px`,
    right), how many corners matched (`matches`) and agreed on that row offset (`agreeing`), how
    many sit on the rectified rows (`on_rows`, |dy| <= ROW_TOLERANCE_PX), how many agree on the
    strongest row offset beyond MAX_ROW_SHIFT_PX from both (`rival`), and a warning where the
    check could not be sure (empty when it could)."""

    dx_px: float
    dy_px: float
    matches: int
    agreeing: int = 0
    on_rows: int = 0
    rival: int = 0
    warning: str = ""


def _vertex(a: float, b: float, c: float) -> float:
    """Where the parabola through (-1, a), (0, b), (1, c) peaks (its sub-sample offset)."""
    den = a - 2 * b + c
    return 0.0 if den == 0 else 0.5 * (a - c) / den


def _refined(
    grey_left: np.ndarray, grey_right: np.ndarray, p_left: np.ndarray, p_right: np.ndarray
) -> np.ndarray | None:
    """The right-minus-left position (2,) px of one matched corner, refined to a tenth of a pixel
    by normalised cross-correlation of the left corner's patch around the right one (ORB's
    coarse pyramid levels place corners a few pixels off); None where the patch is plain, runs
    off an image, or does not correlate."""
    r, s = REFINE_PATCH_PX, REFINE_SEARCH_PX
    (xl, yl), (xr, yr) = np.rint(p_left).astype(int), np.rint(p_right).astype(int)
    h, w = grey_left.shape
    if (
        min(xl - r, yl - r, xr - r - s, yr - r - s) < 0
        or max(xl + r, xr + r + s) >= w
        or max(yl + r, yr + r + s) >= h
    ):
        return None
    patch = grey_left[yl - r : yl + r + 1, xl - r : xl + r + 1]
    if float(patch.std()) < MIN_PATCH_STD:
        return None
    area = grey_right[yr - r - s : yr + r + s + 1, xr - r - s : xr + r + s + 1]
    score = cv2.matchTemplate(area, patch, cv2.TM_CCOEFF_NORMED)
    _, peak, _, (i, j) = cv2.minMaxLoc(score)
    if peak < MIN_CORRELATION or not (0 < i < score.shape[1] - 1 and 0 < j < score.shape[0] - 1):
        return None
    du = _vertex(score[j, i - 1], score[j, i], score[j, i + 1])
    dv = _vertex(score[j - 1, i], score[j, i], score[j + 1, i])
    return np.array([xr - s + i + du - xl, yr - s + j + dv - yl])


def _displacements(rgb_left: np.ndarray, rgb_right: np.ndarray) -> np.ndarray:
    """(N, 2) right-minus-left positions (px) of the corners matched unambiguously, refined."""
    grey = [cv2.cvtColor(np.ascontiguousarray(im), cv2.COLOR_RGB2GRAY) for im in (rgb_left, rgb_right)]
    orb = cv2.ORB.create(
        MAX_CORNERS, edgeThreshold=_ORB_EDGE_PX, patchSize=_ORB_EDGE_PX, fastThreshold=FAST_THRESHOLD
    )
    (kp_l, des_l), (kp_r, des_r) = (orb.detectAndCompute(g, None) for g in grey)
    if des_l is None or des_r is None or len(des_r) < 2:
        return np.zeros((0, 2))
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
    backward = {m.queryIdx: m.trainIdx for m in matcher.match(des_r, des_l)}
    kept = []
    for pair in matcher.knnMatch(des_l, des_r, k=2):
        if len(pair) < 2:
            continue
        best, second = pair
        mutual = backward.get(best.trainIdx) == best.queryIdx
        if mutual and best.distance <= MAX_DESCRIPTOR_BITS and best.distance < RATIO * second.distance:
            d = _refined(grey[0], grey[1], np.array(kp_l[best.queryIdx].pt), np.array(kp_r[best.trainIdx].pt))
            if d is not None:
                kept.append(d)
    return np.array(kept).reshape(-1, 2)


def _row_offsets(dy: np.ndarray) -> tuple[float, int, int]:
    """The row offset (px) the most displacements agree on within ROW_TOLERANCE_PX (each one's
    own dy tried as the hypothesis, the winner refined to its agreeing matches' median), how
    many agree, and how many agree on the best offset beyond MAX_ROW_SHIFT_PX from it and from
    the rectified rows (its rival; 0 if none)."""
    support = (np.abs(dy[:, None] - dy[None, :]) <= ROW_TOLERANCE_PX).sum(axis=1)
    best = int(np.argmax(support))
    agreeing = np.abs(dy - dy[best]) <= ROW_TOLERANCE_PX
    row = float(np.median(dy[agreeing]))
    apart = (np.abs(dy - row) > MAX_ROW_SHIFT_PX) & (np.abs(dy) > MAX_ROW_SHIFT_PX)
    rival = int(support[apart].max()) if apart.any() else 0
    return row, int(support[best]), rival


def _measure(
    rgb_left: np.ndarray, rgb_right: np.ndarray, principal_offset_px: float
) -> tuple[PairShift, int, int]:
    """The pair's shift and how many of its agreeing matches sit the wrong way (further right)
    and the right way (further left), by more than MAX_WRONG_WAY_PX."""
    d = _displacements(rgb_left, rgb_right)
    if not len(d):
        return PairShift(float("nan"), float("nan"), 0), 0, 0
    dx, dy = d[:, 0] - principal_offset_px, d[:, 1]
    row, agreeing, rival = _row_offsets(dy)
    on_row = np.abs(dy - row) <= ROW_TOLERANCE_PX
    on_rows = int((np.abs(dy) <= ROW_TOLERANCE_PX).sum())
    wrong_way = int((dx[on_row] > MAX_WRONG_WAY_PX).sum())
    right_way = int((dx[on_row] < -MAX_WRONG_WAY_PX).sum())
    shift = PairShift(float(np.median(dx[on_row])), row, len(d), agreeing, on_rows, rival)
    return shift, wrong_way, right_way


def pair_shift(rgb_left: np.ndarray, rgb_right: np.ndarray, principal_offset_px: float = 0.0) -> PairShift:
    """What the corners matched between two (H, W, 3) images of the same size say (NaN shifts
    with 0 matches when none match); `principal_offset_px`: the right image's principal point
    cx minus the left's (0 for whole frames, the cut's difference for windows)."""
    return _measure(rgb_left, rgb_right, principal_offset_px)[0]


def _verdict(shift: PairShift, wrong_way: int, right_way: int) -> tuple[str, str]:
    """(refusal, warning) for a pair's shift, `wrong_way` of its agreeing matches sitting to the
    right in the right image and `right_way` to the left; each empty when there is none."""
    if shift.matches < MIN_MATCHES:
        return "", f"only {shift.matches} corners matched between the images: rectification not checked"
    if abs(shift.dy_px) > MAX_ROW_SHIFT_PX:
        sure = shift.agreeing >= MIN_AGREEING and shift.on_rows <= MAX_RIVAL_SHARE * shift.agreeing
        if sure:
            return (
                f"the pair does not look rectified: {shift.agreeing} of {shift.matches} matched corners"
                f" move {shift.dy_px:+.1f} px across the rows between the images (rectify both with"
                " their camera_info first)",
                "",
            )
        return "", (
            f"{shift.agreeing} matched corners move {shift.dy_px:+.1f} px across the rows, "
            f"{shift.on_rows} stay on them: not sure the pair is rectified"
        )
    if shift.dx_px > MAX_WRONG_WAY_PX:
        decided = wrong_way + right_way
        if wrong_way >= MIN_AGREEING and wrong_way >= MIN_SWAP_SHARE * decided:
            return (
                f"the left and right images look swapped: {wrong_way} of {decided} matched corners that"
                " moved sit further right in the right image (in a rectified pair they sit further"
                " left); pass them the other way round",
                "",
            )
        return "", f"{wrong_way} of {decided} matched corners sit the wrong way: not sure of the order"
    if shift.rival >= MIN_AGREEING and shift.rival >= RIVAL_WARN_SHARE * shift.agreeing:
        return "", (
            f"{shift.agreeing} matched corners stay on their rows but {shift.rival} agree on another row"
            " offset: part of the pair may not be rectified"
        )
    return "", ""


def check_rectified_pair(
    rgb_left: np.ndarray, rgb_right: np.ndarray, principal_offset_px: float = 0.0
) -> PairShift:
    """The pair's shift (see `pair_shift`), with a warning where the evidence is thin;
    CalibrationError if it is surely swapped or not rectified."""
    shift, wrong_way, right_way = _measure(rgb_left, rgb_right, principal_offset_px)
    refusal, warning = _verdict(shift, wrong_way, right_way)
    if refusal:
        raise CalibrationError(refusal)
    return replace(shift, warning=warning)
