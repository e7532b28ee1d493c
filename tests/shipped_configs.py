"""The shipped configs whose footsteps the planner reads alone (shared by the planner-config tests)."""

from __future__ import annotations

from pathlib import Path

from tvdcm_ocp.experiments.config_file import load_yaml

ROOT = Path(__file__).resolve().parents[1]


def _plannable(path: Path) -> bool:
    """A config with footsteps, except a random block course (drawn together with its terrain by
    the walk runner)."""
    sec = load_yaml(path)
    gen = sec.data.get("footsteps", {}).get("generator") if sec.has("footsteps") else None
    return sec.has("footsteps") and not (isinstance(gen, dict) and gen.get("type") == "random_blocks")


PLANNABLE_CONFIGS = sorted(p for p in (ROOT / "configs").glob("*.yaml") if _plannable(p))
