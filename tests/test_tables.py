"""Paper fidelity: Table I from the package's own function agrees with the published cells."""

import numpy as np
import pytest

from elmap_cvx.paper.tables import METRICS, PUBLISHED_TABLE1, table1


@pytest.fixture(scope="module")
def published_conventions():
    return table1(conventions="published", progress=False)


@pytest.mark.parametrize("metric", METRICS[1:])
def test_table1_cells_within_003_of_published(published_conventions, metric):
    diff = np.abs(published_conventions.cells[metric] - PUBLISHED_TABLE1[metric])
    assert diff.max() <= 0.03, f"{metric}: ours\n{published_conventions.cells[metric]}\ndiff\n{diff}"


def test_table1_shape_and_normalisation(published_conventions):
    t = published_conventions
    assert len(t.shapes) == 26
    for m in METRICS[1:]:
        assert t.raw[m].shape == (26, 3, 3)
        assert np.isclose((t.raw[m] / t.raw[m].max()).max(), 1.0)
        assert np.all((t.cells[m] > 0) & (t.cells[m] <= 1))
    assert (t.iterations >= 1).all()


def test_printed_jerk_changes_only_the_jerk_row():
    t = table1(shapes=["Angle", "CShape", "Sshape"], conventions="printed", progress=False)
    p = table1(shapes=["Angle", "CShape", "Sshape"], conventions="published", progress=False)
    np.testing.assert_array_equal(t.raw["frechet"][:, :2], p.raw["frechet"][:, :2])
    assert not np.allclose(t.raw["frechet"][:, 2], p.raw["frechet"][:, 2])
    with pytest.raises(ValueError, match="conventions"):
        table1(shapes=["Angle"], conventions="paper")


def test_markdown_can_leave_out_the_time_cells():
    """table1.md holds the metric cells only (the times go to timings/table1.md, so the table does not churn)."""
    from elmap_cvx.paper.tables import METRICS, table1

    t = table1(shapes=["Angle", "Worm"])
    md = t.markdown(metrics=METRICS[1:])
    assert "| time |" not in md and "| frechet |" in md and md.count("\n") == 1 + 9
    assert "| time |" in t.markdown(metrics=("time",)) and "| time |" in t.markdown()
