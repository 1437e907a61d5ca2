"""C1–C4 by start configuration × base model: the table claims.json and the README report.

Pinned from the measured runs: C1 and C2 hold only from the default start (heading π/2, elbow up);
from a heading of 0 with the elbow down PG's first-rectangle platform path is about 0.4 of MPP's,
from q = 0 about 0.5; C3 and C4 fail in every cell. MPP's base displacement at step 250 is closest
to the paper's (Δy ≈ −0.5) from q = 0.
"""

import pytest

from agents import TrajectoryOperator
from mm_phri_env.exceptions import UnknownNameError
from mm_phri_env.paper.sensitivity import sensitivity_markdown, sensitivity_table


@pytest.fixture(scope="module")
def cells():
    return {(c["start"], c["base_model"]): c for c in sensitivity_table(TrajectoryOperator)}


def test_every_run_completes(cells):
    assert len(cells) == 6
    for c in cells.values():
        assert all(o["is_success"] for o in c["runs"].values()), c["runs"]


def test_the_verdicts_move_with_the_start(cells):
    for (start, base), c in cells.items():
        v = {k: e["holds"] for k, e in c["claims"].items()}
        ratio = c["claims"]["C1"]["measured"]["P1_pg_exp1_over_P1_mpp"]
        assert not v["C3"] and not v["C4"], (start, base)
        if start == "heading-pi/2-elbow-up":
            assert v["C1"] and v["C2"] and ratio < 0.16  # measured 0.14 (ideal 0.145)
            assert c["default"] == (base == "lagged")
        elif start == "heading-0-elbow-down":
            assert not v["C1"] and v["C2"] and 0.3 < ratio < 0.5  # measured 0.39-0.42
        else:
            assert not v["C1"] and 0.4 < ratio < 0.6  # measured 0.50-0.54


def test_mpp_displacement_at_step_250(cells):
    d = cells[("zero-approach", "lagged")]["mpp_displacement_250"]
    assert d["dy"] < -0.5  # measured -0.89: down the y axis, like the paper's Fig. 4b
    d0 = cells[("heading-pi/2-elbow-up", "lagged")]["mpp_displacement_250"]
    assert abs(d0["dy"]) < 0.1 and d0["dx"] < -0.5  # from the default start it moves along -x


def test_markdown_marks_the_default_and_bad_starts_raise(cells):
    text = sensitivity_markdown(list(cells.values()))
    assert text.count("(default)") == 1 and text.count("\n") == 8
    with pytest.raises(UnknownNameError, match="zero-approach"):
        sensitivity_table(TrajectoryOperator, starts=("sideways",))
