"""The ``tvdcm`` command line: ``plan``, ``run``, ``check`` and the subcommands other modules register.

Exit status: 0 on success, 2 for a bad config or inadmissible input (nothing is
written), 1 for a failure during the run (solver, simulation). Either error is one line on
stderr: ``tvdcm: error: <field>: <reason>`` or ``tvdcm: failed: <reason>``.

``run`` writes ``<results>/<name>/`` as a whole: the runner fills a hidden folder beside it,
which replaces the previous results only when the run succeeded. A runner module that writes
and resumes its own cases declares ``WRITES_IN_PLACE = True`` and writes into the folder itself.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib
import os
import sys
from pathlib import Path

from tvdcm_ocp._atomic import atomic_write
from tvdcm_ocp.codegen.trust import UnsafeCacheError, check_cache_root
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError, TvdcmError
from tvdcm_ocp.experiments.config_file import load_yaml, show_path
from tvdcm_ocp.experiments.io import check_output_file, check_output_folder, staged_folder
from tvdcm_ocp.experiments.registry import EXPERIMENTS, RunOptions, read_header, runner
from tvdcm_ocp.experiments.schema import NAME_PATTERN, check_name, excerpt
from tvdcm_ocp.experiments.scheduler import check_workers, parse_scheduler

MAX_LINE = 400  # characters of the one error line


def _cmd_plan(args) -> int:
    from tvdcm_ocp.experiments.planning import plan_from_config

    out = check_output_file(args.out, "--out")
    plan = plan_from_config(load_yaml(args.config))
    plan.save(out)
    print(f"wrote {args.out} ({plan.t.size} samples, {plan.t[-1]:.3f} s)")
    return 0


def _results_folder(root: Path, config, config_path: Path) -> tuple[Path, str, str]:
    """(results/<name>, name, kind) with the name a plain folder name and the folder inside root."""
    given = config.has("name")
    header = read_header(config, Path(config_path).stem)
    if not given and not (isinstance(header.name, str) and NAME_PATTERN.fullmatch(header.name)):
        raise ConfigError("name", f"is not given and the config file's name {excerpt(header.name)} is not a plain "
                                  "name (letters, digits, '_', '.', '-'); add name: to the config")
    check_name(header.name, "name")
    final = root / header.name
    if os.path.lexists(final) and (final.is_symlink() or not final.is_dir()):
        raise ConfigError("name", f"{show_path(final)} exists and is not a folder (a link or a file); the results "
                                  "of a run stay inside the results root")
    if Path(os.path.realpath(final)).parent != Path(os.path.realpath(root)):
        raise ConfigError("name", f"{show_path(final)} resolves outside the results root")
    if final.is_dir() and any(final.iterdir()) and not ((final / "config.yaml").is_file() or (final / "cases").is_dir()):
        raise ConfigError("name", f"{show_path(final)} holds files that are not the results of a tvdcm run (no "
                                  "config.yaml); a run replaces the folder: move it away or choose another name")
    return final, header.name, header.kind


def _copy_config(source: Path, target: Path) -> None:
    data = Path(source).read_bytes()
    atomic_write(target, lambda p: p.write_bytes(data), ".yaml")


def _cmd_run(args) -> int:
    root = check_output_folder(args.results, "--results")
    config = load_yaml(args.config)
    final, name, kind = _results_folder(root, config, args.config)
    run = runner(kind)
    parse_scheduler(args.scheduler, "--scheduler")
    check_workers(args.workers, "--workers", args.scheduler)
    options = RunOptions(view=args.view, quiet=args.quiet, workers=args.workers, serial=args.serial,
                         scheduler=args.scheduler, video=not args.no_video, config_dir=Path(args.config).parent)
    if getattr(importlib.import_module(EXPERIMENTS[kind]), "WRITES_IN_PLACE", False):
        metrics = run(config, final, options)
        _copy_config(args.config, final / "config.yaml")
    else:
        with staged_folder(final) as stage:
            metrics = run(config, stage, options)
            _copy_config(args.config, stage / "config.yaml")
    if not args.quiet:
        print(f"results in {Path(args.results) / name}/")
        for key, value in (metrics or {}).items():
            if isinstance(value, (int, float, str)):
                print(f"  {key}: {value}")
    return 0


def _cmd_check(args) -> int:
    from tvdcm_ocp.experiments.check import check_config

    lines = check_config(load_yaml(args.config), args.config)
    print("\n".join(lines))
    print(f"ok: {args.config} passes every check that needs no simulation")
    return 0


def _cmd_export_c(args) -> int:
    from tvdcm_ocp.experiments.export_c import check_zmp_qp_window, export_for, paper_case
    from tvdcm_ocp.experiments.export_folder import check_export_folder, staged_export
    from tvdcm_ocp.experiments.mpc_config import MAX_HORIZON
    from tvdcm_ocp.planning.mpc_problem import MpcParams

    mpc = MpcParams()
    out = check_output_folder(args.out, "--out")
    check_export_folder(out)
    initial = None
    if args.config is not None:
        from tvdcm_ocp.experiments.planning import read_initial_state, read_mpc
        from tvdcm_ocp.experiments.planning_config import check_planning, footsteps_from_config, planner_params_from_config

        config = load_yaml(args.config)
        footsteps = footsteps_from_config(config.section("footsteps", required=True))
        params = planner_params_from_config(config.section("planner"))
        check_planning(footsteps, params, config)
        mpc_config = read_mpc(config)  # the sizes and weights the config plans with; other sections are not needed
        mpc = None if mpc_config is None else mpc_config.params
        # the DCM state the MPC starts from, as `tvdcm plan` resolves it (None: the plan's own)
        initial = read_initial_state(config.section("initial")).resolve(footsteps, params)
    else:
        footsteps, params = paper_case()
    if args.mpc_horizon is not None:
        if not 0 <= args.mpc_horizon <= MAX_HORIZON:
            raise ConfigError("--mpc-horizon", f"must be in [0, {MAX_HORIZON}] samples, got {args.mpc_horizon}")
        base = mpc or MpcParams()
        mpc = dataclasses.replace(base, horizon=args.mpc_horizon) if args.mpc_horizon > 0 else None
    dcm0, dcm_dot0 = initial if initial is not None else (None, None)
    if args.zmp_qp is not None:
        check_zmp_qp_window(footsteps, params, mpc)
    with staged_export(out) as stage:
        info = export_for(stage, footsteps, params, mpc, dcm0=dcm0, dcm_dot0=dcm_dot0, zmp_qp=args.zmp_qp,
                          capacity=args.capacity)
    info = dataclasses.replace(info, out_dir=Path(args.out))
    if info.zmp_qp is not None:
        print(f"ZMP-constrained window: tvdcm_zmp_qp.c ({info.zmp_qp.backend}, N = {info.zmp_qp.n}, "
              f"M = {info.zmp_qp.m} rows per sample, {info.zmp_qp.source_bytes / 1e3:.0f} kB of C)")
    print(f"wrote {info.out_dir}/ ({info.n_steps} steps, {info.n_samples} samples, MPC window {info.mpc_horizon}; "
          f"kernel {info.kernel_source_bytes / 1e3:.0f} kB of C): cd {info.out_dir} && make && ./tvdcm_plan request.txt")
    return 0


DESCRIPTION = ("Humanoid walking on uneven terrain with the time-varying DCM:\n"
               "plan footsteps, run the experiments of the paper, export the planner as C.")
EPILOG = """examples:
  tvdcm plan configs/fig4_stairs_turn.yaml --out plan.npz
  tvdcm run configs/fig4_stairs_turn.yaml
  tvdcm check configs/fig6_cinder_blocks.yaml
  MUJOCO_GL=egl tvdcm run configs/fig6_cinder_blocks.yaml
  tvdcm run configs/push_map.yaml --workers 2
  tvdcm export-c --out build/planner --config configs/fig4_stairs_turn.yaml

exit status: 0 success, 2 bad config or input (nothing written), 1 failure during the run.
"""
RUN_EPILOG = """examples:
  tvdcm run configs/fig3_mpc_lateral.yaml                  # a planning experiment, seconds
  MUJOCO_GL=egl tvdcm run configs/stand.yaml               # MuJoCo balance with frames and video
  tvdcm run configs/stand.yaml --no-video --quiet          # the same, fast and silent
  tvdcm run configs/push_map.yaml --serial                 # a sweep in this process
  tvdcm run configs/fig4_stairs_turn.yaml --results /tmp/r # write /tmp/r/fig4_stairs_turn/
"""
EXPORT_EPILOG = """examples:
  tvdcm export-c --out build/planner            # the paper's 6 s case, MPC N = 100
  tvdcm export-c --out build/fig4 --config configs/fig4_stairs_turn.yaml
  tvdcm export-c --out build/long --config configs/fig4_stairs_turn.yaml --capacity 4000   # plans up to 4000 samples
  cd build/fig4 && make && ./tvdcm_plan request.txt plan.txt
  cmake -S build/fig4 -B build/fig4/cmake && cmake --build build/fig4/cmake
"""


def _cache_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cache-dir", help="folder of the compiled kernels (default: $TVDCM_CACHE_DIR, "
                        "else ~/.cache/tvdcm_ocp; created 0700). The C compiler is $TVDCM_CC, else $CC, else cc")


@contextlib.contextmanager
def _cache_dir(path: str | None):
    """``--cache-dir``, checked (this user's, writable by nobody else), as ``$TVDCM_CACHE_DIR`` for the
    command (and the sweep workers it starts)."""
    if path is None:
        yield
        return
    if str(path) == "":
        raise ConfigError("--cache-dir", "is empty; give a folder such as ~/.cache/tvdcm_ocp")
    check_output_folder(os.path.expanduser(path), "--cache-dir")  # not /, a system folder, $HOME, a file
    try:
        folder = check_cache_root(path)
    except UnsafeCacheError as exc:
        raise ConfigError("--cache-dir", exc.reason) from None
    saved = os.environ.get("TVDCM_CACHE_DIR")
    os.environ["TVDCM_CACHE_DIR"] = str(folder)
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop("TVDCM_CACHE_DIR", None)
        else:
            os.environ["TVDCM_CACHE_DIR"] = saved


def build_parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(prog="tvdcm", description=DESCRIPTION, epilog=EPILOG, formatter_class=raw)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("plan", help="plan the DCM for a footstep config and write a plan file (.npz)",
                       description="Plan the DCM for a footstep config and write the plan file (.npz, SI units).",
                       epilog="example:\n  tvdcm plan configs/fig4_stairs_turn.yaml --out plan.npz", formatter_class=raw)
    p.add_argument("config", type=Path, help="YAML config with footsteps: (and planner:, mpc:, initial:)")
    p.add_argument("--out", required=True, help="plan file to write, e.g. plan.npz")
    _cache_option(p)
    p.set_defaults(func=_cmd_plan)

    r = sub.add_parser("run", help="run an experiment config into results/<name>/",
                       description="Run the experiment a config describes (its kind:) and write its metrics,\n"
                                   "figures and videos into RESULTS/<name>/.", epilog=RUN_EPILOG, formatter_class=raw)
    r.add_argument("config", type=Path, help="YAML experiment config, e.g. configs/fig4_stairs_turn.yaml")
    r.add_argument("--results", default="results", help="results root (default: results)")
    r.add_argument("--view", action="store_true", help="open the MuJoCo viewer (needs a display)")
    r.add_argument("--quiet", action="store_true", help="no progress output")
    r.add_argument("--no-video", action="store_true", help="simulations: write no mp4 video (faster)")
    r.add_argument("--workers", type=int, help="sweeps: Dask worker processes (default: one per core)")
    r.add_argument("--serial", action="store_true", help="sweeps: run every case in this process (debugging)")
    r.add_argument("--scheduler", help="sweeps: address of a running Dask scheduler, e.g. tcp://host:8786")
    _cache_option(r)
    r.set_defaults(func=_cmd_run)

    c = sub.add_parser("check", help="validate a config without simulating and print its summary",
                       description="Validate everything about a config that needs no simulation (every section,\n"
                                   "the plan, reach and swing limits, the start pose against the robot's stance,\n"
                                   "the terrain's MuJoCo model; every case of a sweep) and print a summary.",
                       epilog="example:\n  tvdcm check configs/fig6_cinder_blocks.yaml\n\n"
                              "exit status: 0 valid, 2 invalid (one line names the field).", formatter_class=raw)
    c.add_argument("config", type=Path, help="YAML experiment config, e.g. configs/fig6_cinder_blocks.yaml")
    c.set_defaults(func=_cmd_check)

    e = sub.add_parser("export-c", help="write the planner as a standalone C library (Makefile and CMake)",
                       description="Write the planner as a standalone C99 library sized for a footstep window,\n"
                                   "with a Makefile, a CMakeLists.txt and an example request.",
                       epilog=EXPORT_EPILOG, formatter_class=raw)
    e.add_argument("--out", required=True, help="output directory")
    e.add_argument("--config", type=Path, help="size the planner for this config's footsteps and write its initial "
                                               "state into request.txt (default: the paper's 6 s case)")
    e.add_argument("--mpc-horizon", type=int, help="MPC window N in samples, 0: none "
                   "(default: the config's mpc.horizon, else 100)")
    e.add_argument("--capacity", type=int, help="the most samples a request may give (default: the config's plan's; "
                   "longer step timings plan without a new export)")
    e.add_argument("--zmp-qp", choices=("daqp",), help="also export the ZMP-constrained MPC window (ZMP in the "
                   "support polygon, slacked) as tvdcm_zmp_qp.c, solved by DAQP (linked statically from "
                   "daqp/, copied from the casadi wheel); qrqp was measured unusable (README, C export)")
    e.set_defaults(func=_cmd_export_c)
    return parser


def _one_line(text: str) -> str:
    """Messages may carry a compiler's output or a user's value: one line, at most MAX_LINE long."""
    line = " | ".join(part.strip() for part in str(text).splitlines() if part.strip())
    return line if len(line) <= MAX_LINE else f"{line[:MAX_LINE - 30]}... ({len(line)} characters)"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        with _cache_dir(getattr(args, "cache_dir", None)):
            return args.func(args)
    except (ConfigError, InadmissiblePlanError) as exc:
        print(_one_line(f"tvdcm: error: {exc}"), file=sys.stderr)
        return 2
    except TvdcmError as exc:
        print(_one_line(f"tvdcm: failed: {exc}"), file=sys.stderr)
        return 1
    except OSError as exc:  # the file system failed under a run (disk full, permissions changed)
        where = f"{show_path(exc.filename)}: " if exc.filename else ""
        print(_one_line(f"tvdcm: failed: {where}{exc.strerror or exc}"), file=sys.stderr)
        return 1
    except MemoryError:
        print("tvdcm: failed: out of memory", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
