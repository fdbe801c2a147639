"""slip.md and plots/slip_top.png: the slip of each stance, measured two independent ways that must agree."""

import subprocess
import sys

from sims.run import run_scenario
from sims.slip_report import stance_slips


def test_a_walk_that_slips_centimetres_gets_the_same_slip_from_the_contacts_and_from_the_foots_kinematics(tmp_path):
    """ground mu 0.3 under a controller told 0.5: the feet slide 1-2 cm a stance. The sole centre's drift (the
    foot's kinematics) and the contact points' slip velocity integrated (the plant's contact results) are two
    independent estimates; they agree within 0.5 mm per stance."""
    out = tmp_path / "run"
    result = run_scenario("forward", "kajita_humanoid", out, ["gait.steps=4", "ground.mu=0.3"], quiet=True)
    assert result.summary["status"] == "ok"
    stances = stance_slips(out)
    assert len(stances) >= 6
    assert max(s["slip_kinematic_m"] for s in stances) > 0.005  # it does slip
    for s in stances:
        assert abs(s["slip_kinematic_m"] - s["slip_contacts_m"]) < 5e-4, s
        assert s["peak_phase"] in ("ds", "ss_left", "ss_right")
    report = (out / "slip.md").read_text()
    assert report.count("\n| ") >= len(stances) + 1 and "differ by at most" in report
    assert (out / "plots" / "slip_top.png").stat().st_size > 10_000
    again = subprocess.run([sys.executable, "-m", "sims", "slip-report", str(out)], capture_output=True, text=True)
    assert again.returncode == 0 and (out / "slip.md").read_text() == report
    missing = subprocess.run([sys.executable, "-m", "sims", "slip-report", str(tmp_path / "nothing")],
                             capture_output=True, text=True)  # fmt: skip
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1
