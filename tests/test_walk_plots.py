"""The walk figures say what they show: the push is marked in Fig. 7, the capture plot's axis names
its quantity and keeps an outlier from squashing the predictions, the comparison names the base walk
and has a title, the footholds legend sits outside the soles it would hide."""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.experiments import walk_plots
from tvdcm_ocp.references import walk_footsteps
from tvdcm_ocp.references.terrain import Terrain


def _log(n: int = 400) -> dict:
    t = np.arange(n) * 0.01
    ramp = np.stack([t * 0.3, 0.02 * np.sin(t), np.full(n, 0.8)], axis=1)
    feet = np.stack([ramp * [1, 0, 0] + [0, 0.085, 0], ramp * [1, 0, 0] + [0, -0.085, 0]], axis=1)
    feet[:, :, 2] = 0.0
    return {"t": t, "dcm": ramp, "ref_dcm_plan": ramp + 0.001, "ref_dcm_rk2": ramp, "vrp_cmd": ramp,
            "ref_vrp": ramp, "ref_phase": (np.arange(n) // 50) % 2, "foot_pos": feet, "com": ramp}


def test_fig7_marks_each_push_with_a_labelled_line_and_the_fall():
    fig = walk_plots.fig7_dcm_vrp(_log(), "t", fall_time=3.5, pushes=(2.56,))
    for ax in fig.axes:
        xs = [line.get_xdata()[0] for line in ax.get_lines() if len(line.get_xdata()) == 2
              and line.get_xdata()[0] == line.get_xdata()[1]]
        assert 2.56 in xs and 3.5 in xs
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "push" in labels and "fall (3.50 s)" in labels
    assert any(t.get_text() == "push" for t in fig.axes[0].texts)


def test_the_capture_axis_is_linear_named_and_an_outlier_is_drawn_on_its_top_edge():
    t = np.linspace(0.0, 4.0, 200)
    log = np.stack([t, np.full(200, 0.01), 0.005 + 0.01 * t / 4, 0.006 + 0.01 * t / 4], axis=1)
    log[100, 1] = 0.95  # the DCM error in the tick of a push: 95 cm
    log[101, 2], log[102, 3] = 0.89, 0.40  # and the predictions of that tick and the next
    log[103:110, 2] = 0.06  # the offsets the adjustment answers: 6 cm
    fig = walk_plots.capture_figure(log, trigger=0.02, adjusted=[2.0], title="c")
    ax = fig.axes[0]
    assert ax.get_yscale() == "linear"
    assert "DCM offset" in ax.get_ylabel() and "[cm]" in ax.get_ylabel()
    assert abs(ax.get_ylim()[1] - 1.3 * 6.0) < 1e-9  # the 6 cm offsets in full, the two push ticks off the scale
    assert any(txt.get_text() == "95 cm" for txt in ax.texts)
    assert "off the scale (3 ticks)" in ax.get_legend_handles_labels()[1]
    quiet = walk_plots.capture_figure(log[:90], trigger=0.02, adjusted=[], title="c")
    assert quiet.axes[0].get_ylim()[1] == 4.0  # no push: twice the 2 cm trigger beats 1.3 x 1.5 cm


def test_the_comparison_names_the_base_walk_and_has_a_title():
    row = {"dcm_error_m": {"horizontal_rms": 0.002, "horizontal_max": 0.03}, "landing_error_m": {"max": 0.002},
           "completed": True}
    fig = walk_plots.comparison_figure({"base": row, "every_tick": {**row, "completed": False}},
                                       "fig6: the walk and its variants", {"base": "fig6"})
    assert fig._suptitle.get_text() == "fig6: the walk and its variants"
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["fig6", "every_tick\n(fell)"]


def test_the_footholds_legend_is_below_the_top_view_and_the_steps_are_labelled_legibly():
    steps = walk_footsteps(4, 0.3, 0.17, close_feet=True)
    fig = walk_plots.footholds_figure(steps, Terrain(), [], _log(), "f")
    top = fig.axes[0]
    box = top.get_legend().get_bbox_to_anchor().transformed(top.transAxes.inverted())
    assert box.y1 < 0.0  # anchored below the axes
    numbers = [t for t in top.texts if t.get_text().isdigit()]
    assert len(numbers) == len(steps.steps) and min(t.get_fontsize() for t in numbers) >= 9
    assert fig.axes[1].get_ylabel() == "z [m]" and "true heights" in fig.axes[1].get_title()


def test_the_double_supports_are_shaded_as_one_axvspan_per_band_would_shade_them():
    import matplotlib.pyplot as plt

    log = _log()
    t, ds = log["t"], log["ref_phase"] != 1

    def pixels(shade):
        fig, ax = plt.subplots(figsize=(4, 2), dpi=80)
        ax.plot(t, log["dcm"][:, 1])
        shade(ax)
        fig.canvas.draw()
        out = np.asarray(fig.canvas.buffer_rgba()).copy(), ax.get_xlim(), ax.get_ylim()
        plt.close(fig)
        return out

    def by_axvspan(ax):  # the truth: one span per run of double-support samples
        edges = np.flatnonzero(np.diff(np.r_[0, ds.astype(int), 0]))
        for a, b in zip(edges[::2], edges[1::2]):
            ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.9", lw=0)

    ours, truth = pixels(lambda ax: walk_plots._shade_double_support(ax, t, log["ref_phase"])), pixels(by_axvspan)
    assert np.array_equal(ours[0], truth[0]) and ours[1:] == truth[1:]
