"""The README's Python blocks run as written, and its command lines are commands of ``slosh``."""

import re
import shlex
from pathlib import Path

import pytest

from slosh.cli import parser
from slosh.sim.loop import CASES

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def _blocks(language):
    return re.findall(rf"^```{language}\n(.*?)^```$", README, flags=re.S | re.M)


@pytest.mark.long
def test_python_blocks_run_as_written(tmp_path, monkeypatch):
    blocks = _blocks("python")
    assert blocks
    monkeypatch.chdir(tmp_path)
    namespace = {}
    for number, block in enumerate(blocks, 1):  # one session, block after block, as a reader pastes them
        exec(compile(block, f"README.md, python block {number}", "exec"), namespace)
    plant, schedule, sim = namespace["plant"], namespace["schedule"], namespace["sim"]
    assert plant.modes == schedule.modes == 2 and namespace["x_dot"].shape == (len(plant.state_names),)
    assert list(sim.flights) == list(CASES)


def test_command_lines_parse():
    lines = [line for block in _blocks("") for line in block.splitlines() if line.startswith("slosh ")]
    assert len(lines) >= 5
    for line in lines:
        argv = [{"FILE": "mine.toml", "N": "10"}.get(word, word) for word in shlex.split(line)[1:]]  # placeholders
        if argv == ["--version"]:
            with pytest.raises(SystemExit) as done:
                parser().parse_args(argv)
            assert done.value.code == 0
        else:
            assert parser().parse_args(argv).command == argv[0]
