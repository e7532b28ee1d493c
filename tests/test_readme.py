"""README.md and results/README.md say what is true: the example runs, the commands parse, the
files and configs they name exist, and the README stays a five-minute read."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
from pathlib import Path

import pytest

from tvdcm_ocp.experiments.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
RESULTS_README = (ROOT / "results" / "README.md").read_text()


def _blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", text, flags=re.S)


def test_readme_is_short_and_tells_no_history():
    lines = README.splitlines()
    assert len(lines) <= 200
    assert not re.search(r"\b(was|were|previous(ly)?|issue \d+|before:)\b", README, flags=re.I)


def test_readme_python_example_walks_and_prints_what_the_readme_says(capsys):
    (code,) = _blocks(README, "python")
    assert len([line for line in code.splitlines() if line.strip()]) <= 5
    cwd = os.getcwd()
    os.chdir(ROOT)  # the example names configs/ as a user in a clone would
    try:
        exec(compile(code, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    printed = capsys.readouterr().out.strip()
    assert printed and f"It prints `{printed}`" in README


def test_readme_test_command_is_the_one_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    command = 'pip install -e ".[test]" && pytest -q'
    assert command in ci and command in _blocks(README, "bash")[0]


def _tvdcm_commands(text: str) -> list[list[str]]:
    """Every complete `tvdcm ...` example in backticks or in bash blocks (not the option rows)."""
    found = re.findall(r"`((?:MUJOCO_GL=\w+ )?tvdcm [^`]+)`", text)
    for block in _blocks(text, "bash"):
        found += [line.split("#")[0].split("&&")[0].strip() for line in block.splitlines()
                  if line.strip().startswith(("tvdcm ", "MUJOCO_GL"))]
    commands = []
    for command in found:
        words = shlex.split(command)
        words = words[1:] if words[0].startswith("MUJOCO_GL=") else words
        if "..." in words or "--help" in words or any(w.isupper() for w in words[1:]):  # usage, not an example
            continue
        commands.append(words[1:])
    return commands


@pytest.mark.parametrize("text", [README, RESULTS_README], ids=["README", "results/README"])
def test_documented_commands_parse_and_name_shipped_configs(text):
    commands = _tvdcm_commands(text)
    assert len(commands) >= 5
    parser = build_parser()
    for words in commands:
        args = parser.parse_args(words)
        for value in vars(args).values():
            if isinstance(value, Path) and value.suffix == ".yaml":
                assert (ROOT / value).is_file(), words


def _tracked(folder: str, pattern: str) -> list[Path]:
    """The committed files (a config still being written in this working tree is not yet one)."""
    try:
        out = subprocess.run(["git", "ls-files", folder], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        return [ROOT / line for line in out.splitlines() if Path(line).match(pattern)]
    except (OSError, subprocess.CalledProcessError):
        return sorted((ROOT / folder).glob(pattern))


def test_every_config_and_committed_result_is_documented():
    for config in _tracked("configs", "*.yaml"):
        assert config.name in README, f"{config.name} is not in README.md"
    index = RESULTS_README.split("## Index", 1)[1].split("\n## ", 1)[0]
    folders = {p.relative_to(ROOT / "results").parts[0] for p in _tracked("results", "*") if p.parent != ROOT / "results"}
    for folder in (ROOT / "results" / name for name in sorted(folders)):
        assert f"`{folder.name}/" in index or f"{folder.name}/" in index, f"results/{folder.name} is not indexed"
    named = re.findall(r"`([\w.]+/[\w./{},]+)`", index)
    for name in named:
        first = name.split("/")[0]
        assert (ROOT / "results" / first).is_dir(), name


def test_readme_config_example_is_a_valid_plan_config(tmp_path):
    from tvdcm_ocp.experiments.cli import main

    config = tmp_path / "example.yaml"
    config.write_text(_blocks(README, "yaml")[0])
    assert main(["plan", str(config), "--out", str(tmp_path / "plan.npz")]) == 0
