"""The paper's experiments: the protocol it ran (Section V) and what it measured (Tables I-II).

The protocol, which `houston eval` runs by default (`houston.server.eval.plan`), at least the
paper's counts:

- single (`PAPER_SINGLE`): per method, K passes over the 28 configurations in the paper's
  directions (HOUSTON 4 passes both ways = 224 trials, Open Loop and No-Sim-Data 56, Shared
  (x, y) and Depth-Based 28 left to right);
- multi: N_max = 50 handovers (`MULTI_N_MAX`), 5 trials each (`MULTI_TRIALS`) in the Towards
  (id 0) and Away (id 14) configurations (`MULTI_CONFIGS`), needle visible in the left gripper
  at the start;
- unseen (`PAPER_UNSEEN`): needles 2, 3 and 4 (`UNSEEN_NEEDLES`), the 28 configurations right
  to left, HOUSTON.

The results, which the report sets beside a run's (`houston.server.eval.report`): Table I
(`PAPER_TABLE_ONE`: single handovers per method, HOUSTON per direction, unseen needles) and
Table II (`PAPER_TABLE_TWO`: multiple handovers), transcribed from the paper.
"""

from __future__ import annotations

from dataclasses import dataclass

from houston.core.bench import ARM_NAMES, arm_on_side
from houston.server.stats import ChainSummary, clopper_pearson, summarize_chains
from houston.sim.configurations import N_CONFIGURATIONS

__all__ = [
    "MULTI_CONFIGS",
    "MULTI_N_MAX",
    "MULTI_TRIALS",
    "PAPER_OPEN_LOOP",
    "PAPER_SINGLE",
    "PAPER_TABLE_ONE",
    "PAPER_TABLE_TWO",
    "PAPER_UNSEEN",
    "UNSEEN_NEEDLES",
    "LineKey",
    "PaperChains",
    "PaperLine",
    "Protocol",
]

MULTI_CONFIGS = {"towards": 0, "away": 14}
MULTI_TRIALS = 5
MULTI_N_MAX = 50
UNSEEN_NEEDLES = (2, 3, 4)
LEFT_TO_RIGHT, RIGHT_TO_LEFT = (arm_on_side("left"),), (arm_on_side("right"),)  # by the giver


@dataclass(frozen=True)
class Protocol:
    """How a method was run: passes over the 28 configurations, in each direction named by
    its giver."""

    passes: int
    givers: tuple[str, ...] = ARM_NAMES

    @property
    def trials(self) -> int:
        return self.passes * len(self.givers) * N_CONFIGURATIONS


# The paper's counts (Table I), keyed by method name (`houston.control.methods.METHOD_NAMES`).
# HOUSTON: 108/112 per direction = 4 passes x 28 both ways. Open Loop 28/56 and No Sim Data
# 53/56: 56 = 28 configurations x both directions. Shared (x, y) 2/28 and Depth-Based 6/28:
# one pass of 28; the paper names no direction for them, and only a split of whole passes
# keeps every configuration tried once, so left to right: "each trial starts with the needle
# in the left gripper" (Section III, problem statement).
PAPER_SINGLE: dict[str, Protocol] = {
    "houston": Protocol(4),
    "houston_verified": Protocol(4),
    "open_loop": Protocol(1),
    "shared_xy": Protocol(1, LEFT_TO_RIGHT),
    "no_sim_data": Protocol(1),
    "depth_based": Protocol(1, LEFT_TO_RIGHT),
    # Ours, beside the paper's methods they change: their counts.
    "houston_compensated": Protocol(4),
    "open_loop_compensated": Protocol(1),
}
# Needles unseen in training (Table I, lower part): 28 each, "Right to Left".
PAPER_UNSEEN = Protocol(1, RIGHT_TO_LEFT)

# A line of Table I: method, giver (None: both directions together), needle id.
LineKey = tuple[str, str | None, int]


@dataclass(frozen=True)
class PaperLine:
    """A line of the paper's Table I as printed: successes / total, % success, 95% interval
    (%), completion time on the robot (s, mean ± std), failures P / X / Y. `derived`: not a
    printed line but the sum of printed ones."""

    label: str
    successes: int
    total: int
    percent: float
    low: float
    high: float
    time_mean_s: float
    time_std_s: float
    failures: tuple[int, int, int]
    derived: bool = False

    @property
    def rate(self) -> float:
        """The rate the paper's counts give (its printed % can differ in the last digit)."""
        return self.successes / self.total


@dataclass(frozen=True)
class PaperChains:
    """A line of the paper's Table II: per trial (handovers, s per handover, failure mode or
    None), and the printed averages (handovers, s per handover)."""

    label: str
    trials: tuple[tuple[int, float, str | None], ...]
    avg_num: float
    avg_time_s: float

    def summary(self) -> ChainSummary:
        return summarize_chains([n for n, _, _ in self.trials], [f is not None for _, _, f in self.trials])


def _paper_table_one() -> dict[LineKey, PaperLine]:
    # Table I of the paper ("Single Handover Physical Experiments", tab:single_handover_results),
    # transcribed as printed; times are seconds on the dVRK. Its 96.3% for 108/112 is printed so
    # (108/112 = 96.4%); the marks use the counts.
    left, right = ARM_NAMES
    printed: dict[LineKey, PaperLine] = {
        ("open_loop", None, 1): PaperLine("Open Loop", 28, 56, 50.0, 36.3, 63.7, 14.85, 2.43, (0, 0, 28)),
        ("shared_xy", None, 1): PaperLine(
            "Shared (x, y) Grasp Policy", 2, 28, 7.1, 0.9, 23.5, 19.41, 4.23, (0, 0, 26)
        ),
        ("no_sim_data", None, 1): PaperLine("No Sim Data", 53, 56, 94.6, 85.1, 98.9, 24.58, 3.39, (3, 0, 0)),
        ("depth_based", None, 1): PaperLine(
            "Depth-Based Presentation", 6, 28, 21.4, 8.3, 41.0, 32.61, 7.42, (22, 0, 0)
        ),
        ("houston", left, 1): PaperLine(
            "HOUSTON (Left to Right)", 108, 112, 96.3, 91.1, 99.0, 21.45, 3.08, (4, 0, 0)
        ),
        ("houston", right, 1): PaperLine(
            "HOUSTON (Right to Left)", 108, 112, 96.3, 91.1, 99.0, 23.93, 3.20, (1, 0, 3)
        ),
        ("houston", right, 2): PaperLine(
            "HOUSTON (Right to Left, Needle 2)", 26, 28, 92.9, 76.5, 99.1, 23.79, 2.55, (1, 0, 1)
        ),
        ("houston", right, 3): PaperLine(
            "HOUSTON (Right to Left, Needle 3)", 25, 28, 89.3, 71.8, 97.7, 23.15, 3.46, (3, 0, 0)
        ),
        ("houston", right, 4): PaperLine(
            "HOUSTON (Right to Left, Needle 4)", 21, 28, 75.0, 55.1, 89.3, 23.44, 4.13, (5, 0, 2)
        ),
    }
    # The paper prints no line for HOUSTON over both directions: the sum of its two lines.
    parts = [printed[("houston", g, 1)] for g in ARM_NAMES]
    k, n = sum(p.successes for p in parts), sum(p.total for p in parts)
    low, high = clopper_pearson(k, n)
    both = PaperLine(
        "HOUSTON (both directions)",
        k,
        n,
        round(100 * k / n, 1),
        round(100 * low, 1),
        round(100 * high, 1),
        float("nan"),
        float("nan"),
        (
            sum(p.failures[0] for p in parts),
            sum(p.failures[1] for p in parts),
            sum(p.failures[2] for p in parts),
        ),
        derived=True,
    )
    return {("houston", None, 1): both, **printed}


PAPER_TABLE_ONE: dict[LineKey, PaperLine] = _paper_table_one()

# Table II of the paper ("Multiple Handover Physical Experiments", tab:multi_handover_results),
# N_max = 50: Num / Time (s per handover) / F per trial, and its printed averages. (The printed
# Towards T/H, 26.56, is the handover-weighted mean of the trials' times; the Away one, 25.13,
# matches neither that, 25.18, nor the plain mean, 25.23.)
PAPER_TABLE_TWO: dict[str, PaperChains] = {
    "away": PaperChains(
        "Away config.",
        ((12, 25.40, "Y"), (45, 25.34, "P"), (23, 25.42, "P"), (35, 24.71, "P"), (16, 25.28, "X")),
        26.20,
        25.13,
    ),
    "towards": PaperChains(
        "Towards config.",
        ((50, 26.57, None), (50, 26.76, None), (50, 27.00, None), (20, 25.08, "Y"), (23, 26.48, "P")),
        38.60,
        26.56,
    ),
}
# Open Loop's success rate on the robot (fraction of trials), the simulator's faithfulness check.
PAPER_OPEN_LOOP = PAPER_TABLE_ONE[("open_loop", None, 1)].rate
