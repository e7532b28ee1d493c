"""--out and --results never write into the filesystem root, a system folder, the home folder itself or
over files tvdcm did not write; export-c refuses a folder holding someone else's files up front,
writes nothing when it fails and refuses a --zmp-qp window it cannot build within its memory bound."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.experiments.export_c import ZMP_QP_MEMORY_BYTES, zmp_qp_memory_bytes
from tvdcm_ocp.experiments.export_folder import MANIFEST

ROOT = Path(__file__).resolve().parents[1]
PLAN = {"name": "p", "kind": "plan", "figures": [],
        "footsteps": {"generator": {"type": "flat", "n_steps": 2, "stride": 0.2}}, "planner": {"dt": 0.005}}


def _cli(tmp_path, capsys, *argv, config: dict = PLAN) -> tuple[int, str]:
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(config))
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        status = main(list(argv))
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    return status, err


def _tree(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in sorted(folder.rglob("*"))}


@pytest.mark.parametrize("command", ["run", "export-c"])
@pytest.mark.parametrize("where, said", [("/", "system folder"), ("/usr", "system folder /usr"),
                                         ("/etc/tvdcm", "system folder /etc"), ("/bin/../lib/x", "system folder"),
                                         ("~", "home folder"), ("", "is empty")])
def test_output_folders_refuse_the_root_system_folders_and_home_itself(tmp_path, capsys, command, where, said):
    where = os.path.expanduser(where)
    argv = ["run", "c.yaml", "--results", where, "--quiet"] if command == "run" else ["export-c", "--out", where]
    before = _tree(tmp_path)
    status, err = _cli(tmp_path, capsys, *argv)
    option = "--results" if command == "run" else "--out"
    assert status == 2 and err.startswith(f"tvdcm: error: {option}: ") and said in err, err
    assert _tree(tmp_path) == {**before, "c.yaml": _tree(tmp_path)["c.yaml"]}


def test_plan_out_refuses_an_existing_file_that_is_not_a_plan_and_replaces_its_own(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("my notes\n")
    status, err = _cli(tmp_path, capsys, "plan", "c.yaml", "--out", "notes.txt")
    assert status == 2 and "--out" in err and "not a plan file" in err
    assert (tmp_path / "notes.txt").read_text() == "my notes\n"
    assert _cli(tmp_path, capsys, "plan", "c.yaml", "--out", "plan.npz")[0] == 0
    assert _cli(tmp_path, capsys, "plan", "c.yaml", "--out", "plan.npz")[0] == 0  # its own output: replaced
    status, err = _cli(tmp_path, capsys, "plan", "c.yaml", "--out", "/etc/plan.npz")
    assert status == 2 and "system folder /etc" in err


def test_run_refuses_a_results_folder_that_holds_files_of_no_run(tmp_path, capsys):
    mine = tmp_path / "results" / "p"
    mine.mkdir(parents=True)
    (mine / "thesis.tex").write_text("years of work\n")
    status, err = _cli(tmp_path, capsys, "run", "c.yaml", "--results", "results", "--quiet")
    assert status == 2 and err.startswith("tvdcm: error: name: ") and "not the results of a tvdcm run" in err
    assert sorted(p.name for p in mine.iterdir()) == ["thesis.tex"]
    (mine / "thesis.tex").unlink()
    assert _cli(tmp_path, capsys, "run", "c.yaml", "--results", "results", "--quiet")[0] == 0  # empty: fine
    assert _cli(tmp_path, capsys, "run", "c.yaml", "--results", "results", "--quiet")[0] == 0  # its own: replaced


def test_export_refuses_a_folder_holding_someone_elses_makefile_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "planner"
    out.mkdir()
    (out / "Makefile").write_text("all:\n\techo mine\n")
    (out / "main.c").write_text("int main(void) { return 0; }\n")
    before = _tree(out)
    status, err = _cli(tmp_path, capsys, "export-c", "--out", "planner", "--config", "c.yaml")
    assert status == 2 and "'Makefile', which export-c did not write" in err
    assert _tree(out) == before and (out / "Makefile").read_text() == "all:\n\techo mine\n"


def test_export_replaces_its_own_export_beside_the_build_but_not_an_edited_file(tmp_path, capsys):
    out = tmp_path / "planner"
    assert _cli(tmp_path, capsys, "export-c", "--out", "planner", "--config", "c.yaml")[0] == 0
    manifest = json.loads((out / MANIFEST).read_text())["files"]
    assert {"Makefile", "main.c", "tvdcm_planner.c", "request.txt"} <= set(manifest)
    (out / "tvdcm_plan").write_text("a build product")  # what make leaves beside the export
    (out / "build").mkdir()
    assert _cli(tmp_path, capsys, "export-c", "--out", "planner", "--config", "c.yaml", "--mpc-horizon", "20")[0] == 0
    assert "#define TVDCM_MPC_HORIZON 20" in (out / "tvdcm_config.h").read_text()
    assert (out / "tvdcm_plan").is_file() and (out / "build").is_dir()
    assert not list(tmp_path.glob(".planner.export-*"))  # no staging folder left
    with open(out / "main.c", "a") as f:
        f.write("/* my change */\n")
    status, err = _cli(tmp_path, capsys, "export-c", "--out", "planner", "--config", "c.yaml")
    assert status == 2 and "main.c changed since export-c wrote it" in err
    assert (out / "main.c").read_text().endswith("/* my change */\n")


def test_an_export_interrupted_half_way_writes_nothing(tmp_path):
    """Ctrl-C while the ZMP window is generated, after the planner's files are: no folder, no staging."""
    out = tmp_path / "a" / "planner"
    proc = subprocess.Popen([sys.executable, "-m", "tvdcm_ocp.experiments.cli", "export-c", "--out", str(out),
                             "--zmp-qp", "daqp", "--mpc-horizon", "250"], cwd=ROOT, stderr=subprocess.PIPE,
                            # a job started in the background of a non-interactive shell (a CI runner's)
                            # inherits SIGINT ignored, and Python then installs no KeyboardInterrupt:
                            # the child gets Ctrl-C as a terminal gives it
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob("a/.planner.export-*/tvdcm_planner.c")) and proc.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    assert proc.poll() is None, "the export ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    assert proc.returncode != 0
    assert sorted(p.name for p in tmp_path.rglob("*")) == []  # not even the parent folder


@pytest.mark.parametrize("horizon, said", [("0", "needs an MPC window"), ("1000", "GiB to generate")])
def test_zmp_qp_windows_without_mpc_or_beyond_the_memory_bound_are_refused_up_front(tmp_path, capsys, horizon,
                                                                                   said):
    start = time.perf_counter()
    status, err = _cli(tmp_path, capsys, "export-c", "--out", "planner", "--zmp-qp", "daqp",
                       "--mpc-horizon", horizon)
    assert status == 2 and err.startswith("tvdcm: error: --mpc-horizon: ") and said in err
    assert not (tmp_path / "planner").exists()
    assert time.perf_counter() - start < 60  # refused before generating (the 1000 window took > 6 GiB)


_MEASURE = """
import sys, tempfile
from pathlib import Path
from tvdcm_ocp.compiled.zmp_qp_export import write_zmp_qp


def status(key):  # [bytes] from /proc/self/status
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith(key + ":"))


before = status("RssAnon")  # file-backed pages vary with the page cache (fault-around): heap only
with tempfile.TemporaryDirectory() as d:
    write_zmp_qp(Path(d), int(sys.argv[1]), int(sys.argv[2]))
print(status("VmHWM") - status("RssFile") - status("RssShmem") - before)  # peak growth of the heap
"""


def test_the_zmp_qp_memory_estimate_bounds_the_measured_growth_and_the_bound_admits_the_tested_window():
    n, m = 100, 6
    out = subprocess.run([sys.executable, "-c", _MEASURE, str(n), str(m)], capture_output=True, text=True,
                         cwd=ROOT, check=True)
    grown = int(out.stdout.split()[-1])
    assert 0 < grown <= zmp_qp_memory_bytes(n, m), (grown, zmp_qp_memory_bytes(n, m))
    assert zmp_qp_memory_bytes(n, m) <= 4 * grown  # an estimate, not a refusal of everything
    assert zmp_qp_memory_bytes(400, 6) <= ZMP_QP_MEMORY_BYTES < zmp_qp_memory_bytes(1000, 6)


def test_a_forged_manifest_cannot_make_an_export_touch_files_outside_its_folder(tmp_path, capsys):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me\n")
    assert _cli(tmp_path, capsys, "export-c", "--out", "planner", "--config", "c.yaml")[0] == 0
    manifest = tmp_path / "planner" / MANIFEST
    files = json.loads(manifest.read_text())["files"]
    manifest.write_text(json.dumps({"files": {**files, "../victim.txt": "0" * 64}}))
    status, err = _cli(tmp_path, capsys, "export-c", "--out", "planner", "--config", "c.yaml", "--mpc-horizon", "20")
    assert status == 2 and "is not a manifest export-c wrote" in err
    assert victim.read_text() == "keep me\n"
