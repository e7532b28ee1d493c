"""The top-level keys of the ``metrics.json`` a simulation runner writes, declared beside the runner.

A walk or a balance run takes minutes, so whether a committed ``metrics.json`` still has the keys
today's code writes cannot be learnt by rerunning it in CI. Each simulation runner declares its keys
as a :class:`MetricKeys` and checks every metrics dict against it before writing: a key added to
(or removed from) the metrics without the declaration fails the first run of any test that
simulates, and ``tests/test_results_keys.py`` compares every committed ``metrics.json`` with the
declaration, without simulating.
"""

from __future__ import annotations

from dataclasses import dataclass

from tvdcm_ocp.errors import TvdcmError


@dataclass(frozen=True)
class MetricKeys:
    """``always``: in every metrics.json of the runner (or, when its value was not a finite number,
    named in ``notes`` as ``key...: not computed: ...``, see ``io.drop_non_finite``); ``sometimes``:
    only in some outcomes (e.g. why a run ended early)."""

    runner: str
    always: tuple[str, ...]
    sometimes: tuple[str, ...] = ()

    def missing(self, metrics: dict) -> list[str]:
        noted = {str(n).split(":", 1)[0].split(".", 1)[0] for n in metrics.get("notes", [])}
        return [k for k in self.always if k not in metrics and k not in noted]

    def undeclared(self, metrics: dict) -> list[str]:
        return [k for k in metrics if k not in self.always and k not in self.sometimes]

    def checked(self, metrics: dict) -> dict:
        """``metrics`` unchanged; raises TvdcmError when they and the declaration disagree."""
        missing, extra = self.missing(metrics), self.undeclared(metrics)
        if missing or extra:
            raise TvdcmError(f"{self.runner}: the metrics and their declared keys disagree (missing "
                             f"{missing}, undeclared {extra}); update METRIC_KEYS in the runner module")
        return metrics
