"""The README's set-up section stays runnable: two commands (the main job, the tests), the main job's
config and subcommand exist, `tvdcm check` accepts it, and what the section says the job runs
(three walks of 19.4 s simulated) is what the config describes."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

from tvdcm_ocp.experiments.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
SETUP = README.split("## Set up", 1)[1].split("\n## ", 1)[0]


def _commands() -> list[str]:
    (block,) = re.findall(r"```bash\n(.*?)```", SETUP, flags=re.S)
    return [line.strip() for line in block.splitlines() if line.strip()]


def test_set_up_is_two_commands_the_main_job_and_the_tests_as_ci_runs_them():
    job, tests = _commands()
    assert job == "pip install -e . && MUJOCO_GL=egl tvdcm run configs/fig6_cinder_blocks.yaml"
    assert tests == 'pip install -e ".[test]" && pytest -q'
    assert tests in (ROOT / ".ci" / "run").read_text()


def test_the_main_job_parses_names_a_shipped_config_and_passes_tvdcm_check(capsys):
    job = _commands()[0].split("&&")[1].split()
    assert job[0] == "MUJOCO_GL=egl" and job[1] == "tvdcm"
    args = build_parser().parse_args(job[2:])
    assert args.func.__name__ == "_cmd_run" and (ROOT / args.config).is_file()
    assert main(["check", str(ROOT / args.config)]) == 0
    summary = capsys.readouterr().out
    walks = re.search(r"(\d+) walk\(s\), ([\d.]+) s simulated in all", summary)
    per_walk = re.search(r"([\d.]+) s simulated\n", summary)
    said = re.search(r"runs (\w+) walks, ([\d.]+) s simulated each", " ".join(SETUP.split()))
    assert said and walks and per_walk
    assert {"three": 3}[said.group(1)] == int(walks.group(1))
    assert said.group(2) == f"{float(per_walk.group(1)):.1f}"
    for variant in re.findall(r"^  - \{name: (\w+)", (ROOT / args.config).read_text(), flags=re.M):
        assert f"`{variant}`" in SETUP


def test_the_check_subcommand_the_set_up_names_exists():
    assert "`tvdcm check CONFIG`" in SETUP
    args = build_parser().parse_args(shlex.split("check configs/fig6_cinder_blocks.yaml"))
    assert args.func.__name__ == "_cmd_check"
