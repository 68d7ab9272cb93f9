"""Figure saving (PDF + PNG >= 200 dpi with provenance metadata), provenance records and timing files."""

from __future__ import annotations

import json

import pytest

from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.figures import MIN_DPI, check_formats, save_figure
from elmap_cvx.plotting import _pyplot


def test_save_figure_writes_pdf_and_png_with_metadata(tmp_path):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [0, 1])
    paths = save_figure(fig, tmp_path / "fig.png", ("pdf", "png"), dpi=72, command="python x.py", title="T")
    plt.close(fig)
    assert [p.name for p in paths] == ["fig.pdf", "fig.png"]
    assert paths[0].read_bytes().startswith(b"%PDF")
    from PIL import Image

    with Image.open(paths[1]) as im:
        dpi = im.info.get("dpi", (0, 0))[0]
        assert round(dpi) >= MIN_DPI  # a lower dpi request is raised to the minimum
        assert "python x.py" in im.info["Description"] and "numpy" in im.info["Description"]
        assert im.size[0] >= 2 * MIN_DPI * 0.9  # 2 inches at >= 200 dpi (tight bounding box)
    assert b"python x.py" in paths[0].read_bytes() or b"Subject" in paths[0].read_bytes()


def test_check_formats():
    assert check_formats("pdf,png") == ("pdf", "png")
    assert check_formats([".SVG"]) == ("svg",)
    with pytest.raises(ValueError, match="formats"):
        check_formats("jpeg")
    with pytest.raises(ValueError, match="formats"):
        check_formats("")


def test_provenance_records_versions_and_commit():
    p = provenance.provenance("cmd")
    for key in ("command", "git commit", "elmap_cvx", "numpy", "scipy", "cvxpy", "toppra", "pin", "osqp"):
        assert key in p
    md = provenance.markdown("cmd")
    assert "`cmd`" in md and "numpy" in md


def test_timings_round_trip(tmp_path):
    path = timings.write(tmp_path, "exp", {"fit": 1.23456789}, command="python exp.py")
    rec = json.loads(path.read_text())
    assert rec["seconds"] == {"fit": 1.234568} and rec["command"] == "python exp.py"
    assert "numpy" in rec["provenance"] and "git commit" in rec["provenance"]
    assert timings.read(tmp_path, "exp")["cores"] >= 1
    assert "fit 1.23 s" in timings.markdown(tmp_path, "exp")
    assert timings.read(tmp_path, "missing") == {} and timings.markdown(tmp_path, "missing") == ""
