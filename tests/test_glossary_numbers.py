"""The glossary's numbers are the code's: each number it states for a constant is read from the
text and compared with the constant, so a change to either shows here."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from houston.control.grasp_policy import GraspPolicyConfig
from houston.control.handover_config import VerifyConfig
from houston.control.presentation import PresentationConfig
from houston.core.needle_state import MIN_INLIERS
from houston.core.tool import LND
from houston.perception.ransac import RansacConfig
from houston.server.bench.cpu_load import MAX_HOGS
from houston.server.bus.connection import STALE_AFTER_S
from houston.server.eval.paper import MULTI_N_MAX
from houston.sim.configurations import N_CONFIGURATIONS
from houston.sim.look import LAB_A_SEED, LAB_B_SEED
from houston.sim.needle import NEEDLES

GLOSSARY = (Path(__file__).resolve().parents[1] / "docs" / "glossary.md").read_text()
GLOSSARY_FLAT = " ".join(GLOSSARY.split())  # a phrase may break across lines
NUMBER = r"(\d+(?:\.\d+)?)"

# (what, the phrase with the number as its group(s), the code's values in the glossary's units)
CLAIMS: list[tuple[str, str, tuple[float, ...]]] = [
    ("freshness rule", rf"`STALE_AFTER_S` \({NUMBER} s\)", (STALE_AFTER_S,)),
    ("inliers needed", rf"`MIN_INLIERS` = {NUMBER}", (MIN_INLIERS,)),
    ("RANSAC inlier radius", rf"inlier radius \({NUMBER} mm\)", (1000 * RansacConfig().inlier_radius_m,)),
    (
        "RANSAC iterations",
        rf"{NUMBER} iterations, {NUMBER} mm inlier radius",
        (RansacConfig().iterations, 1000 * RansacConfig().inlier_radius_m),
    ),
    ("LND shaft", rf"an {NUMBER} mm shaft", (1000 * LND.shaft_diameter_m,)),
    (
        "needle radii",
        rf"radius {NUMBER} mm\), 2–4 are unseen in training"
        rf" \({NUMBER} mm; {NUMBER} mm in dark steel; {NUMBER} mm\)",
        tuple(1000 * NEEDLES[k].radius_m for k in (1, 2, 3, 4)),
    ),
    (
        "policy step",
        rf"halves \(β = {NUMBER}\) when the vote flips and the axis stops below {NUMBER} mm",
        (GraspPolicyConfig().beta, 1000 * GraspPolicyConfig().min_step_m),
    ),
    (
        "tolerance box",
        rf"\({NUMBER} × {NUMBER} × {NUMBER} cm\)",
        tuple(100 * v for v in PresentationConfig().box_size_m),
    ),
    ("N_max", rf"the most handovers in a row a chain runs \({NUMBER}\)", (MULTI_N_MAX,)),
    ("configurations", rf"One of the paper's {NUMBER} ways", (N_CONFIGURATIONS,)),
    ("single suite", rf"handovers over the {NUMBER} configurations", (N_CONFIGURATIONS,)),
    ("verified closes", rf"\(up to {NUMBER} closes\)", (VerifyConfig().max_closes,)),
    ("hogs", rf"`MAX_HOGS` = {NUMBER}", (MAX_HOGS,)),
    ("lab looks", rf"Lab A \(look {NUMBER}\) is .*? lab B \(look {NUMBER}\)", (LAB_A_SEED, LAB_B_SEED)),
]


@pytest.mark.parametrize(("what", "phrase", "values"), CLAIMS, ids=[c[0] for c in CLAIMS])
def test_the_glossary_states_the_codes_number(what: str, phrase: str, values: tuple[float, ...]) -> None:
    found = re.search(phrase, GLOSSARY_FLAT)
    assert found is not None, f"the glossary no longer says {what} as {phrase!r}"
    stated = tuple(float(g) for g in found.groups())
    np.testing.assert_allclose(stated, values, rtol=1e-9, atol=1e-9, err_msg=what)
