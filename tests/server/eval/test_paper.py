"""The paper's experiments: Tables I and II transcribed exactly, intervals from its counts, and a
protocol that runs at least its counts."""

import re

from houston.server.eval.paper import (
    MULTI_TRIALS,
    PAPER_SINGLE,
    PAPER_TABLE_ONE,
    PAPER_TABLE_TWO,
    PAPER_UNSEEN,
)
from houston.server.stats import clopper_pearson

# The paper's own lines (Table I and II of the seed paper, LaTeX source), copied verbatim: the
# table in the code must say the same.
PAPER_TABLE_ONE_TEX = r"""
\textsc{Open Loop} & $28/56$ & $50.0$ & $36.3$ & $63.7$ & $\mathbf{14.85 \pm 2.43}$ & $0$ & $0$ & $28$\\
\textsc{Shared $(x, y)$ Grasp Policy} & $2/28$ & $7.1$ & $0.9$ & $23.5$ & $19.41\pm 4.23$ & $0$ & $0$ & $26$\\
\textsc{No Sim Data} & $53/56$ & $94.6$ & $85.1$ &  $98.9$ &$24.58 \pm 3.39$& $3$ & $0$ & $0$ \\
\textsc{Depth-Based Presentation} & $6/28$ & $21.4$ & $8.3$ & $41.0$ & $32.61 \pm 7.42$ & $22$ & $0$ & $0$\\
\textsc{\algname{} (Left to Right)} & $\mathbf{108/112}$ & $\mathbf{96.3}$ & $91.1$ & $99.0$ & $21.45 \pm 3.08$ & $4$ & $0$ & $0$\\
\textsc{\algname{} (Right to Left)} & $\mathbf{108/112}$ & $\mathbf{96.3}$ & $91.1$ &  $99.0$& $23.93 \pm 3.20$ & $1$ & $0$ & $3$\\
\textsc{\algname{} (Right to Left, Needle 2)} & $26/28$ & $92.9$ & $76.5$ & $99.1$ & $23.79 \pm 2.55$ & $1$ & $0$ & $1$\\
\textsc{\algname{} (Right to Left, Needle 3)} & $25/28$ & $89.3$ & $71.8$ & $97.7$ & $23.15 \pm 3.46$ & $3$ & $0$ & $0$\\
\textsc{\algname{} (Right to Left, Needle 4)} & $21/28$ & $75.0$ & $55.1$ & $89.3$ & $23.44 \pm 4.13$ & $5$ & $0$ & $2$\\
"""  # noqa: E501
PAPER_TABLE_TWO_TEX = r"""
Away config. & $12$ & $25.40$ & Y & $45$ & $25.34$ & P & $23$ & $25.42$ & P & $\mathbf{35}$ & $24.71$ & P & $16$ & $25.28$ & X & $26.20$ & $25.13$\\
Towards config. & $\mathbf{50}$ & $\mathbf{26.57}$ & $\mathbf{-}$ & $\mathbf{50}$ & $26.76$ & $-$ & $\mathbf{50}$ & $27.00$ & $-$ & $20$ & $25.08$ & Y & $23$ & $26.48$ & P & $38.60$ & $26.56$\\
"""  # noqa: E501


def _cells(tex_line):
    cells = tex_line.rstrip("\\").split("&")
    return [re.sub(r"\\mathbf\{(.*?)\}|\$|\\textsc\{|\}", r"\1", c).strip() for c in cells]


def test_the_paper_table_one_is_transcribed_exactly():
    printed = {p.label: p for p in PAPER_TABLE_ONE.values() if not p.derived}
    lines = [line for line in PAPER_TABLE_ONE_TEX.strip().splitlines()]
    assert len(lines) == len(printed) == 9
    for line in lines:
        label, counts, percent, low, high, time, p, x, y = _cells(line)
        label = label.replace("\\algname{", "HOUSTON").replace("$(x, y)$", "(x, y)")
        label = re.sub(r"\s+", " ", label.replace("{", "")).strip()
        row = printed[label]
        mean, std = (float(v) for v in time.split("\\pm"))
        assert f"{row.successes}/{row.total}" == counts
        assert (row.percent, row.low, row.high) == (float(percent), float(low), float(high))
        assert (row.time_mean_s, row.time_std_s, row.failures) == (mean, std, (int(p), int(x), int(y)))
    # A few values read straight off the paper.
    assert PAPER_TABLE_ONE[("open_loop", None, 1)].failures == (0, 0, 28)
    assert PAPER_TABLE_ONE[("houston", "PSM2", 4)].rate == 21 / 28
    assert PAPER_TABLE_ONE[("houston", "PSM1", 1)].time_mean_s == 21.45
    both = PAPER_TABLE_ONE[("houston", None, 1)]
    assert both.derived and (both.successes, both.total, both.failures) == (216, 224, (5, 0, 3))


def test_the_paper_intervals_are_clopper_pearson_of_its_counts():
    for p in PAPER_TABLE_ONE.values():
        low, high = clopper_pearson(p.successes, p.total)
        assert (round(100 * low, 1), round(100 * high, 1)) == (p.low, p.high), p.label


def test_the_paper_table_two_is_transcribed_exactly():
    for line in PAPER_TABLE_TWO_TEX.strip().splitlines():
        cells = _cells(line)
        row = PAPER_TABLE_TWO[cells[0].split()[0].lower()]
        trials = [
            (int(cells[i]), float(cells[i + 1]), None if cells[i + 2] == "-" else cells[i + 2])
            for i in range(1, 16, 3)
        ]
        assert list(row.trials) == trials
        assert (row.avg_num, row.avg_time_s) == (float(cells[16]), float(cells[17]))
    assert PAPER_TABLE_TWO["away"].trials[1] == (45, 25.34, "P")
    assert PAPER_TABLE_TWO["towards"].avg_num == 38.60


def test_the_plan_runs_at_least_the_papers_counts():
    for method, proto in PAPER_SINGLE.items():
        # A method of ours: at least the count of the paper's method it changes (the compensated
        # ones), or else HOUSTON's.
        beside = method.removesuffix("_compensated")
        paper = PAPER_TABLE_ONE.get((beside, None, 1), PAPER_TABLE_ONE[("houston", None, 1)])
        assert proto.trials >= paper.total, method
    for needle in (2, 3, 4):
        assert PAPER_UNSEEN.trials >= PAPER_TABLE_ONE[("houston", "PSM2", needle)].total
    assert all(len(p.trials) == MULTI_TRIALS for p in PAPER_TABLE_TWO.values())
