"""The figures read as a researcher would publish them: checked on the Figure objects
(titles, axis labels and units, scales, aspect, legends), not only that a PNG exists."""
from __future__ import annotations

import math

import numpy as np
import pytest

from bha_ros.analysis.bag_figures import load_label, pressure_unit, pressures_figure, tracking_figure
from bha_ros.analysis.bag_report import plot_bag
from bha_ros.analysis.plots import backbones_figure, tip_response_figure
from bha_ros.analysis.workspace_plot import workspace_figure
from bha_ros.bag import BagReader, BagWriter
from bha_ros.bag import messages as msgs
from bha_ros.bag.typestore import default_typestore
from bha_ros.names import BELLOWS_NAMES
from bha_ros.snapshot import ArmSnapshot

T0_NS = 2_000_000_000


def _legend_texts(ax) -> list[str]:
    legends = [a for a in ax.get_children() if type(a).__name__ == "Legend"]
    return [t.get_text() for leg in legends for t in leg.get_texts()]


def _bones(bend_m: float, out_of_plane_m: float = 0.0) -> list[np.ndarray]:
    s = np.linspace(0.0, 1.0, 5)[:, None]
    return [np.hstack([bend_m * s**2 + 0.02 * (b % 3 - 1), out_of_plane_m * s, 0.25 * s + 0.25 * (b // 3)])
            for b in range(6)]


def test_backbones_in_mm_at_equal_scale_with_bellows_and_projections_named():
    fig = backbones_figure([(0.0, _bones(0.0, 0.01)), (0.5, _bones(0.08, 0.01))], "Backbones")
    front, side = fig.axes
    assert front.get_title() == "x-z projection (front view)" and side.get_title() == "y-z projection (side view)"
    for ax, axis in ((front, "x"), (side, "y")):
        assert ax.get_xlabel() == f"{axis} (mm)" and ax.get_ylabel() == "z along the undeformed arm (mm)"
        assert ax.get_aspect() == 1.0
    # z in mm like x: the arm's 500 mm height is on the axis, not 0.5
    assert front.dataLim.y1 == pytest.approx(500.0)
    legend = _legend_texts(front) + _legend_texts(side)
    assert {"bellows b1", "bellows b2", "bellows b3"} <= set(legend)
    assert {"t = 0.000 s", "t = 0.500 s"} <= set(legend)


def test_planar_backbones_have_one_projection():
    fig = backbones_figure([(0.0, _bones(0.05))], "planar")
    assert len(fig.axes) == 1 and fig.axes[0].get_title().startswith("x-z projection")


def test_backbones_refuse_a_name_per_backbone_mismatch():
    with pytest.raises(ValueError, match="3 names for 6 backbones"):
        backbones_figure([(0.0, _bones(0.0))], "x", bellows_names=["a", "b", "c"])


def test_small_pressures_in_kpa_and_set_points_drawn_over_the_measured():
    t = np.linspace(0.0, 1.0, 11)
    p = np.full((11, 6), 800.0)  # the paper scenario: 0.008 bar
    fig = pressures_figure((t, p), (t, p), "Bellows pressures")
    for k, ax in enumerate(fig.axes):
        assert ax.get_ylabel() == "gauge pressure (kPa)" and ax.get_title() == f"section {k + 1}"
        measured = [line for line in ax.lines if line.get_label().endswith("measured")]
        setpoints = [line for line in ax.lines if line.get_label().endswith("set-point")]
        assert len(measured) == len(setpoints) == 3
        assert min(s.get_zorder() for s in setpoints) > max(m.get_zorder() for m in measured)
        assert all(s.get_linestyle() == "--" for s in setpoints)
        assert max(ax.get_ylim()) > 0.8 > min(ax.get_ylim())  # drawn in kPa
    assert fig.axes[-1].get_xlabel() == "time (s)"


def test_pressure_unit_bar_from_a_tenth_of_a_bar():
    assert pressure_unit(800.0) == ("kPa", 1e3) and pressure_unit(1e4) == ("bar", 1e5)
    assert pressure_unit(1.2e5) == ("bar", 1e5)


def test_tracking_error_on_a_log_scale_with_the_push_and_tolerance_marked():
    t = np.linspace(0.0, 6.0, 601)
    target = np.array([[0.1, 0.0, 0.3]])
    tip = np.tile(target, (601, 1))
    tip[:, 0] -= 0.2 * np.exp(-t / 0.3)  # from 200 mm off to well below a micrometre
    error = np.linalg.norm(tip - target, axis=1)
    fig = tracking_figure(t, tip, np.array([0.0]), target, error, "Tip tracking",
                          loads=[(3.0, [0.0, 1.0, 0.0, 0.0, 0.0, 0.0])], tolerance_m=0.002)
    x_ax, _, _, err_ax = fig.axes
    assert err_ax.get_yscale() == "log" and err_ax.get_ylabel() == "|tip - target| (mm)"
    low, high = err_ax.get_ylim()
    assert low <= 1e-3 and high >= 200.0  # settled sub-millimetre errors and the step both in range
    assert "1 N push (+y)" in _legend_texts(x_ax) and "2 mm tolerance" in _legend_texts(err_ax)
    for ax in fig.axes:
        assert any(line.get_xdata()[0] == 3.0 for line in ax.lines if line.get_linestyle() == "-.")
    assert [ax.get_ylabel() for ax in fig.axes[:3]] == ["x (mm)", "y (mm)", "z (mm)"]


def test_load_labels():
    assert load_label([0.0, 0.0, -2.5]) == "2.5 N push (-z)"
    assert load_label([0.0, 0.0, 0.0, 0.1, 0.0, 0.0]) == "load removed"


def test_tip_response_labels():
    t = np.linspace(0.0, 1.0, 50)
    tip = np.column_stack([0.01 * np.sin(t), np.zeros(50), np.full(50, 0.5)])
    fig = tip_response_figure(t, tip, "Tip response, full model", "p = 1 bar")
    (ax,) = fig.axes
    assert ax.get_title() == "Tip response, full model"
    assert ax.get_xlabel() == "time (s)" and ax.get_ylabel() == "tip transverse displacement (mm)"
    assert _legend_texts(ax) == ["tip x, p = 1 bar"]  # planar: no y curve


def test_workspace_in_mm_equal_aspect_and_few_3d_ticks():
    rng = np.random.default_rng(1)
    tips = np.column_stack([rng.uniform(-0.3, 0.3, 200), rng.uniform(-0.3, 0.3, 200), rng.uniform(0.4, 0.7, 200)])
    fig = workspace_figure(tips, "Workspace")
    top, _colourbar, side, view = fig.axes
    assert (top.get_xlabel(), top.get_ylabel()) == ("x (mm)", "y (mm)") and top.get_aspect() == 1.0
    assert side.get_aspect() == 1.0 and side.get_ylabel() == "z (mm)"
    assert view.get_zlabel() == "z (mm)"
    fig.canvas.draw()
    for axis in (view.xaxis, view.yaxis, view.zaxis):
        low, high = sorted(axis.get_view_interval())
        shown = [label for loc, label in zip(axis.get_majorticklocs(), axis.get_ticklabels())
                 if low <= loc <= high and label.get_text()]
        assert 2 <= len(shown) <= 5, [t.get_text() for t in shown]
        boxes = [t.get_window_extent() for t in shown]
        assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])


def _snapshot(t: float) -> ArmSnapshot:
    x = 0.02 * math.cos(10 * t)
    plates = np.array([[x / 4, 0.0, 0.25, 0, 0, 0, 1], [x, 0.0, 0.5, 0, 0, 0, 1]], dtype=float)
    return ArmSnapshot(time_s=t, pressures_pa=np.full(6, 800.0), node_positions_m=_bones(x),
                       bellows_lengths_m=np.full(6, 0.25), plate_poses=plates)


def test_bag_report_titles_say_what_is_drawn_not_the_bag(tmp_path):
    path = tmp_path / "my_bag_folder"
    store = default_typestore().types
    vector3 = store["geometry_msgs/msg/Vector3"]
    with BagWriter(path) as bag:
        for i in range(200):
            t, stamp = i / 100, T0_NS + i * 10_000_000
            snap = _snapshot(t)
            bag.write("/bha/arm_state", msgs.ARM_STATE, msgs.serialize(msgs.arm_state(snap, BELLOWS_NAMES, stamp)),
                      stamp)
            bag.write("/bha/pressure", msgs.BELLOWS_PRESSURES,
                      msgs.serialize(msgs.bellows_pressures(BELLOWS_NAMES, snap.pressures_pa, stamp)), stamp + 1)
            if i == 0:
                bag.write("/bha/tip_target", msgs.POINT_STAMPED,
                          msgs.serialize(msgs.point_stamped([0.0, 0.0, 0.5], stamp)), stamp)
            if i == 100:
                wrench = store["geometry_msgs/msg/WrenchStamped"](
                    header=msgs.header(stamp), wrench=store["geometry_msgs/msg/Wrench"](
                        force=vector3(x=1.0, y=0.0, z=0.0), torque=vector3(x=0.0, y=0.0, z=0.0)))
                bag.write("/bha/tip_wrench", "geometry_msgs/msg/WrenchStamped", msgs.serialize(wrench), stamp)
    figures: dict = {}
    with BagReader(path) as bag:
        plot_bag(bag, tmp_path / "out", figures=figures)
    assert set(figures) == {"tip_response.png", "backbone.png", "pressures.png", "tracking.png"}
    titles = {name: (fig._suptitle.get_text() if fig._suptitle else fig.axes[0].get_title())
              for name, fig in figures.items()}
    assert titles == {"tip_response.png": "Tip response", "backbone.png": "Bellows backbones",
                      "pressures.png": "Bellows pressures", "tracking.png": "Tip tracking"}
    assert figures["pressures.png"].axes[0].get_ylabel() == "gauge pressure (kPa)"
    assert "1 N push (+x)" in _legend_texts(figures["tracking.png"].axes[0])
    assert figures["tracking.png"].axes[3].get_yscale() == "log"
    for name in figures:
        assert (tmp_path / "out" / name).stat().st_size > 0


def test_rotation_and_gripper_get_a_panel_of_their_own_with_their_held_set_points():
    """Eight-channel data: a third panel with the rotation section and the gripper; an
    end-effector-only set-point leaves the bellows at theirs (bag_series.held)."""
    from bha_ros.analysis.bag_series import held

    t = np.linspace(0.0, 1.0, 11)
    measured = np.full((11, 8), 0.3e5)
    setpoint = np.full((11, 8), np.nan)
    setpoint[0, :6] = 0.3e5  # the controller's six bellows
    setpoint[5, 6:] = (0.6e5, 0.9e5)  # then `bha gripper`/`bha rotate`: rotation and gripper only
    kept = held(setpoint)
    assert np.all(kept[5:, :6] == 0.3e5) and np.all(np.isnan(kept[:5, 6:])) and np.all(kept[5:, 7] == 0.9e5)
    fig = pressures_figure((t, measured), (t, kept), "Valve channel pressures")
    assert [ax.get_title() for ax in fig.axes] == ["section 1", "section 2", "rotation section and gripper"]
    labels = [line.get_label() for line in fig.axes[2].lines]
    assert labels == ["rotation measured", "rotation set-point", "gripper measured", "gripper set-point"]
    assert fig.axes[2].get_ylabel() == "gauge pressure (bar)"
    six = pressures_figure((t, measured[:, :6]), None, "Bellows pressures")
    assert len(six.axes) == 2
