"""The README's "Python API" examples run as written and do what they say."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _api_blocks() -> list:
    text = README.read_text()
    section = text[text.index("## Python API") :]
    section = section[: section.index("\n## ", 1)]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_the_readme_has_both_examples():
    blocks = _api_blocks()
    assert len(blocks) == 2
    assert "run_scenario" in blocks[0] and "DiagramBuilder" in blocks[1]


@pytest.mark.parametrize("index", [0, 1], ids=["sweep", "own-diagram"])
def test_a_readme_example_runs_and_walks(tmp_path, monkeypatch, capsys, index):
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(_api_blocks()[index], f"README-python-api-{index}", "exec"), namespace)  # noqa: S102
    out = capsys.readouterr().out
    if index == 0:
        lines = out.strip().splitlines()
        assert len(lines) == 2 and all(" ok " in line for line in lines)
        assert (tmp_path / "runs" / "sweep_ss_0.4" / "summary.json").exists()
        assert namespace["result"].summary["max_friction_ratio"] <= 1.0
    else:
        com = namespace["com"]
        assert namespace["controller"].qp_failures == 0
        assert abs(com[2] - 0.542) < 0.03  # upright at the nominal CoM height
        assert 0.35 < com[0] < 0.45  # walked the two 0.2 m steps forward
