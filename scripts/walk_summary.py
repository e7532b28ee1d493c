"""Print the walking table from results/*/metrics.json and the wall times of timing.json beside it
(run the walk configs first: timing.json is not committed).

    python scripts/walk_summary.py
"""

from __future__ import annotations

import json
from pathlib import Path

RUNS = [("fig6_cinder_blocks", "Fig. 6 blocks, replan at double support"),
        ("fig6_cinder_blocks/every_tick", "Fig. 6 blocks, MPC every tick"),
        ("fig6_cinder_blocks/constant_omega", "Fig. 6 blocks, constant ω"),
        ("walk_flat", "flat 12 × 0.30 m, replan at double support"),
        ("walk_flat/every_tick", "flat, MPC every tick"),
        ("walk_flat/constant_omega", "flat, constant ω"),
        ("walk_turning", "turn, 10 × 0.25 m on r = 1.5 m"),
        ("walk_fast", "flat 8 × 0.25 m, 1.0 s steps (0.2 s DS)"),
        ("walk_fast/step_0.4s", "flat, 0.4 s steps (0.08 s DS): fastest")]


def row(label: str, m: dict) -> str:
    e, tick = m["dcm_error_m"], m.get("tick_ms_median", {"time_tick": float("nan")})
    return (f"| {label} | {m['footholds_reached']}/{m['steps_planned']} | {e['horizontal_rms'] * 100:.2f} / "
            f"{e['horizontal_max'] * 100:.1f} cm | {m['landing_error_m']['max'] * 1e3:.1f} mm | "
            f"{m['stance_slip_m']['max'] * 1e3:.2f} mm | {m['peak_vertical_force_mg']['total']:.2f} m g | "
            f"{m['qp_failures']} | {tick['time_tick']:.3f} ms | {m.get('real_time_factor', float('nan')):.2f} |")


def main() -> None:
    root = Path(__file__).resolve().parents[1] / "results"
    print("| run | footholds | DCM error | landing max | slip max | peak F_z | QP failures | tick median | RTF |")
    print("|---|---|---|---|---|---|---|---|---|")
    for path, label in RUNS:
        f = root / path / "metrics.json"
        if f.is_file():
            timing = f.with_name("timing.json")
            print(row(label, {**json.loads(f.read_text()), **(json.loads(timing.read_text()) if timing.is_file() else {})}))


if __name__ == "__main__":
    main()
