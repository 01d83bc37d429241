"""The reliability table: of the answers at or above each confidence, how many, the share right
(a ghost on an empty scene is never right), and the ghosts."""

import math

from houston.perception.evaluation import reliability


def test_the_table_counts_answers_right_and_ghosts_at_each_threshold():
    answers = [
        (0.9, True, False),
        (0.6, True, False),
        (0.5, False, False),
        (0.25, False, True),
        (0.1, True, False),
    ]
    rows = {r.threshold: r for r in reliability(answers, (0.0, 0.3, 0.55, 0.95))}
    assert (rows[0.0].answers, rows[0.0].false_positives) == (5, 1) and math.isclose(
        rows[0.0].right_share, 3 / 5
    )
    assert (rows[0.3].answers, rows[0.3].false_positives) == (3, 0) and math.isclose(
        rows[0.3].right_share, 2 / 3
    )
    assert (rows[0.55].answers, rows[0.55].right_share) == (2, 1.0)
    assert rows[0.95].answers == 0 and math.isnan(rows[0.95].right_share)


def test_a_ghost_marked_right_still_counts_as_wrong():
    (row,) = reliability([(0.8, True, True)], (0.5,))
    assert (row.answers, row.right_share, row.false_positives) == (1, 0.0, 1)
