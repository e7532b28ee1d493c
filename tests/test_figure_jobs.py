"""Figures drawn in the figure process are the files drawn here, byte for byte; a figure that fails
raises its error from ``wait`` and the process goes on; only plot modules may be called; the child
is used only where a core is spare; a log is written uncompressed and reads back exactly."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from tvdcm_ocp.experiments import figure_jobs
from tvdcm_ocp.experiments.figure_jobs import FigureError, FigureJob, FigureProcess, InlineFigures
from tvdcm_ocp.experiments.io import write_npz

PLOTS = "tvdcm_ocp.experiments.walk_plots"


def _log(n: int = 3000) -> dict:
    t = np.arange(n) * 2e-3
    ramp = np.stack([t * 0.3, 0.05 * np.sin(3 * t), 0.8 + 0.01 * np.cos(t)], axis=1)
    return {"t": t, "dcm": ramp, "ref_dcm_plan": ramp + 1e-3, "ref_dcm_rk2": ramp, "vrp_cmd": ramp,
            "ref_vrp": ramp, "ref_phase": (np.arange(n) // 400) % 2}


def _jobs(folder):
    rows = {"base": {"dcm_error_m": {"horizontal_rms": 0.01, "horizontal_max": 0.03}, "landing_error_m": {"max": 0.002},
                     "completed": True}}
    return [FigureJob(PLOTS, "fig7_dcm_vrp", folder / "fig7.png", (_log(), "a walk", 4.5, (1.0,)), tight=False),
            FigureJob(PLOTS, "comparison_figure", folder / "comparison.png", (rows, "variants"))]


def test_the_figure_process_writes_the_same_files_as_drawing_them_here(tmp_path):
    (tmp_path / "here").mkdir()
    (tmp_path / "child").mkdir()
    inline = InlineFigures()
    for job in _jobs(tmp_path / "here"):
        inline.submit(job)
    assert [d["path"] for d in inline.wait()] == [str(tmp_path / "here" / n) for n in ("fig7.png", "comparison.png")]
    child = FigureProcess()
    try:
        for job in _jobs(tmp_path / "child"):
            child.submit(job)
        done = child.wait()
    finally:
        child.close()
    assert [d["path"] for d in done] == [str(tmp_path / "child" / n) for n in ("fig7.png", "comparison.png")]
    assert all(d["cpu_s"] > 0 for d in done)
    for name in ("fig7.png", "comparison.png"):
        assert (tmp_path / "child" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()
    assert child._proc.returncode == 0  # closed: the child ended on its own


def test_a_failing_figure_raises_from_wait_and_the_next_figures_are_still_drawn(tmp_path):
    child = FigureProcess()
    try:
        child.submit(FigureJob(PLOTS, "fig7_dcm_vrp", tmp_path / "bad.png", ({"t": np.arange(3.0)}, "no traces")))
        with pytest.raises(FigureError, match=r"bad\.png: KeyError: 'dcm'"):
            child.wait()
        child.submit(_jobs(tmp_path)[1])
        assert [d["path"] for d in child.wait()] == [str(tmp_path / "comparison.png")]
    finally:
        child.close()
    assert not (tmp_path / "bad.png").exists()


def test_a_job_may_call_only_a_plot_module():
    with pytest.raises(ValueError, match="figure module"):
        FigureJob("os", "system", "x.png", ("true",))


def test_the_child_is_started_only_where_a_core_is_spare(monkeypatch):
    monkeypatch.setattr(figure_jobs.os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setattr(figure_jobs.os, "getloadavg", lambda: (1.5, 0.0, 0.0))  # back-to-back walks
    assert figure_jobs.spare_core()
    monkeypatch.setattr(figure_jobs.os, "getloadavg", lambda: (1.6, 0.0, 0.0))  # the other core mostly busy
    assert not figure_jobs.spare_core()
    assert isinstance(figure_jobs.figure_renderer(), InlineFigures)
    monkeypatch.setattr(figure_jobs.os, "sched_getaffinity", lambda pid: {0})
    monkeypatch.setattr(figure_jobs.os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert not figure_jobs.spare_core()  # one core: the child would only wait for it


def test_no_figure_expected_means_no_child_process():
    assert isinstance(figure_jobs.figure_renderer(enabled=False), InlineFigures)


def test_a_log_is_written_uncompressed_and_reads_back_exactly(tmp_path):
    log = {"t": np.arange(5) * 2e-3, "dcm": np.full((5, 3), np.nan), "phase": np.array([0, 1, 1, 2, 0])}
    path = write_npz(tmp_path / "log.npz", log)
    with zipfile.ZipFile(path) as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_STORED}
    back = np.load(path)
    for k, v in log.items():
        np.testing.assert_array_equal(back[k], v)
        assert back[k].dtype == v.dtype


def test_a_walk_draws_the_same_figures_in_the_figure_process_as_inline(tmp_path, monkeypatch):
    from tests.walking_fixtures import TINY_WALK
    from tvdcm_ocp.experiments import walk
    from tvdcm_ocp.experiments.registry import RunOptions
    from tvdcm_ocp.experiments.schema import Section

    config = {**TINY_WALK, "name": "tiny", "kind": "walk", "video": {"enabled": False}}
    where = {}
    for mode, spare in (("child", True), ("inline", False)):
        monkeypatch.setattr(figure_jobs, "spare_core", lambda spare=spare: spare)
        walk.run(Section(config, ""), tmp_path / mode, RunOptions(quiet=True, video=False))
        timing = json.loads((tmp_path / mode / "timing.json").read_text())["phases"]["figures_drawn"]
        where[mode] = timing["where"]
        assert timing["files"] == ["fig7_dcm_vrp.png", "footholds.png"]
    assert where == {"child": "FigureProcess", "inline": "InlineFigures"}
    for name in ("fig7_dcm_vrp.png", "footholds.png"):
        assert (tmp_path / "child" / name).read_bytes() == (tmp_path / "inline" / name).read_bytes()
