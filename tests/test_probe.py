"""The calibration probe: a straight insertion on the paired test poses."""

import pytest

from mcexp.core.uncertainty import PoseUncertainty
from mcexp.studies.probe import main, straight_insertion


def test_a_straight_insertion_at_the_exact_estimate_succeeds():
    rows = straight_insertion("pih", 0.256, trials=2, uncertainty=PoseUncertainty(0.0, 0.0))
    assert [r["reason"] for r in rows] == ["success", "success"]
    assert rows[0]["dx_mm"] == rows[0]["dtheta_deg"] == 0.0


def test_a_hole_far_off_its_estimate_defeats_it():
    rows = straight_insertion("pih", 0.128, trials=3, uncertainty=PoseUncertainty(0.05, 0.0))
    far = [r for r in rows if abs(r["dx_mm"]) > 15]  # beyond the 10 mm chamfer
    assert far and not any(r["success"] for r in far)


def test_probe_rejects_unknown_parameters(capsys):
    with pytest.raises(SystemExit):
        main(["stiffness=3"])
    assert "expected KEY=VALUE with KEY one of" in capsys.readouterr().err
