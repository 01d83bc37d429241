"""The evaluation report of a run: Tables I and II beside the paper's, checks, targets and plots."""

from houston.server.eval.report.aggregate import (
    METHOD_LABELS,
    comparison,
    table_one,
    table_one_lines,
    table_two,
)
from houston.server.eval.report.faithfulness import faithfulness
from houston.server.eval.report.figures import figures
from houston.server.eval.report.hold_check import hold_check_agreement, hold_check_markdown
from houston.server.eval.report.markdown import INSIDE, OUTSIDE
from houston.server.eval.report.targets import targets
from houston.server.eval.report.write import load_run, write_report

__all__ = [
    "INSIDE",
    "METHOD_LABELS",
    "OUTSIDE",
    "comparison",
    "faithfulness",
    "figures",
    "hold_check_agreement",
    "hold_check_markdown",
    "load_run",
    "table_one",
    "table_one_lines",
    "table_two",
    "targets",
    "write_report",
]
