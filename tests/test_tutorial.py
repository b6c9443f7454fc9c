"""docs/tutorial.md stays true: its two YAML files are valid, the robot's checks hold and the
closed loop does what the text says (the mass estimate moves from 0.5 kg towards 1.5 kg)."""
import re
from pathlib import Path

import roboadapt

DOC = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"


def test_tutorial_files_work(tmp_path):
    blocks = re.findall(r"```yaml\n(.*?)```", DOC.read_text(), re.S)
    assert len(blocks) == 2
    (tmp_path / "my_arm.yaml").write_text(blocks[0])
    (tmp_path / "track.yaml").write_text(blocks[1])
    robot = roboadapt.load(tmp_path / "my_arm.yaml")
    assert [p.expression for p in robot.base_parameters] == ["Izz_tool", "mx_tool", "my_tool", "m_tool"]
    assert all(r.holds for r in robot.check())
    m = roboadapt.simulate(tmp_path / "track.yaml").metrics
    mass_hat, mass = m["final_a_hat"][3], m["a_true"][3]
    assert mass == 1.5 and abs(mass_hat - mass) < 0.5 * abs(0.5 - mass)
