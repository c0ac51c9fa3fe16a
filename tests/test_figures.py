"""Figures a user reads: legible at their saved size, labelled by the real metric, titled by bus,
road and model, and a paper report that stands alone in a real browser.

CLI runs use the installed ``busopt`` executable (``tests/busopt_exe.py``); the figure content is
checked by redrawing the figure from the JSON that run wrote (``draw_*`` functions), or, for the
crossing figures, from an in-process simulation.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from busopt.bus import Bus
from busopt.plotting import MIN_DPI, MIN_TEXT_PX, MIN_WIDTH_PX, draw_crossing, save_figure, smallest_text_px
from busopt.plotting_comfort import draw_seat_map, draw_seat_metrics
from busopt.plotting_design import draw_histories, draw_landscape, draw_speed_limits
from busopt.road import Bump, Hump, Route
from busopt.simulate import simulate
from tests.busopt_exe import run_busopt
from tests.report_files import png_info

# -- helpers ----------------------------------------------------------------------------------------


def texts_of(fig: Figure) -> list[str]:
    """Every non-empty text of a drawn figure (titles, labels, ticks, legends, annotations)."""
    from matplotlib.text import Text

    return [t.get_text() for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]


def drawn(fig: Figure) -> Figure:
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig


def _run_ok(*args, cwd) -> None:
    proc = run_busopt(*args, cwd=cwd)
    assert proc.returncode == 0, proc.stderr


MULTI_FEATURE_TOML = """
[seats]
positions = [0.0, 4.5, 9.0]
[[road.features]]
position = 0.0
type = "hump"
height = 0.075
chord = 3.7
[[road.features]]
position = 30.0
type = "bump"
height = 0.05
length = 2.0
[run]
speeds = [4.0, 8.0]
"""

VDV_OPTIMIZE_TOML = """
[comfort]
metric = "vdv"
limit = 0.8
[run]
speeds = [6.0]
[optimize]
objective = "comfort"
comfort_constraint = true
scan_points = 5
starts = 1
"""

NO_COMFORTABLE_SPEED_TOML = """
[comfort]
metric = "peak"
limit = 0.05
[speed_limit]
v_min = 2.0
v_max = 10.0
scan_step = 1.0
"""


# -- item 14: one legibility floor for every figure -------------------------------------------------


def test_save_figure_raises_a_small_figure_to_the_legibility_floor(tmp_path):
    fig = Figure(figsize=(3.0, 2.0))
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1], label="a line")
    ax.legend(fontsize=3)
    ax.set_title("tiny", fontsize=4)
    ax.tick_params(labelsize=2)
    path = save_figure(fig, tmp_path / "small.png", dpi=40)
    info = png_info(path)
    assert info["dpi"] == pytest.approx(max(MIN_DPI, MIN_WIDTH_PX / 3.0), rel=1e-3)
    assert info["width"] >= MIN_WIDTH_PX
    # After the save (the figure is drawn), no text is smaller than the floor at the saved size.
    assert smallest_text_px(fig, info["dpi"]) >= MIN_TEXT_PX - 1e-9
    assert info["text"]["Title"] == "tiny"


def test_every_cli_figure_is_at_least_the_floor(tmp_path):
    """Each command's PNGs at their saved size: >= MIN_WIDTH_PX wide, >= MIN_DPI (the paper
    study's, checked in tests/test_study_paper.py, were 384 x 252 px at 60 dpi)."""
    (tmp_path / "multi.toml").write_text(MULTI_FEATURE_TOML)
    _run_ok("simulate", "multi.toml", "--out", "sim", cwd=tmp_path)
    _run_ok("comfort", "--out", "comfort", cwd=tmp_path)
    _run_ok("loads", "--out", "loads", cwd=tmp_path)
    pngs = sorted(tmp_path.glob("*/*.png"))
    assert len(pngs) >= 10
    for png in pngs:
        info = png_info(png)
        assert info["width"] >= MIN_WIDTH_PX and info["dpi"] >= MIN_DPI - 0.01, (png.name, info)
        assert info["text"].get("Software") == "busopt", png.name


# -- item 10: optimize figures labelled by the real metric -------------------------------------------


@pytest.fixture(scope="module")
def vdv_optimum(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("vdv")
    (folder / "vdv.toml").write_text(VDV_OPTIMIZE_TOML)
    _run_ok("optimize", "vdv.toml", "--out", "out", cwd=folder)
    assert {"landscape.png", "histories.png"} <= {p.name for p in (folder / "out").iterdir()}
    return json.loads((folder / "out" / "result.json").read_text())


def _colorbar_label(fig: Figure) -> str:
    labels = [ax.get_ylabel() for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert len(labels) == 1
    return labels[0]


def _hlines(ax) -> list[float]:
    """y of every horizontal line drawn across the axes (axhline)."""
    out = []
    for line in ax.get_lines():
        x, y = (np.asarray(v, float) for v in line.get_data())
        if x.size == 2 and y.size == 2 and y[0] == y[1] and tuple(x) == (0.0, 1.0):
            out.append(float(y[0]))
    return out


def test_vdv_landscape_colour_bar_says_vdv_in_its_unit(vdv_optimum):
    assert vdv_optimum["criterion"]["metric"] == "vdv"
    label = _colorbar_label(draw_landscape(vdv_optimum))
    assert "VDV" in label and "1.75" in label and "peak" not in label


@pytest.mark.parametrize("objective, metric, expected", [
    ("peak", "vdv", "peak |a| [m/s²]"),
    ("comfort", "weighted_rms", "$a_w$"),
    ("max-speed-limit", "vdv", "speed limit [m/s]"),
])
def test_landscape_colour_bar_names_each_objective(vdv_optimum, objective, metric, expected):
    result = {**vdv_optimum, "objective_name": objective, "criterion": {**vdv_optimum["criterion"], "metric": metric}}
    assert expected in _colorbar_label(draw_landscape(result))


def test_vdv_histories_draw_no_vdv_limit_on_the_acceleration_axis(vdv_optimum):
    fig = draw_histories(vdv_optimum)
    ax_a, ax_d = fig.axes[:2]
    assert "acceleration" in ax_a.get_ylabel() and "m/s²" in ax_a.get_ylabel()
    assert _hlines(ax_a) == []  # 0.8 m/s^1.75 is not an acceleration
    legend = [t.get_text() for t in ax_a.get_legend().get_texts()]
    assert any("VDV" in t and "0.8" in t for t in legend), legend
    travel = next(c["bound"] for c in vdv_optimum["constraints"] if c["kind"] == "travel")
    assert sorted(_hlines(ax_d)) == pytest.approx([-travel, travel])


def test_peak_limit_is_drawn_on_the_acceleration_axis(vdv_optimum):
    # The same result as if the criterion were peak |a| <= 0.5 m/s^2: that bound is an acceleration.
    criterion = {**vdv_optimum["criterion"], "metric": "peak", "field": "peak_acceleration", "limit": 0.5,
                 "unit": "m/s^2"}
    constraints = [({**c, "bound": 0.5, "unit": "m/s^2"} if c["kind"] == "comfort-objective" else c)
                   for c in vdv_optimum["constraints"]]
    fig = draw_histories({**vdv_optimum, "criterion": criterion, "constraints": constraints})
    assert sorted(_hlines(fig.axes[0])) == pytest.approx([-0.5, 0.5])


# -- item 12 (figure): no comfortable speed ---------------------------------------------------------


def test_speed_limit_figure_says_when_no_speed_is_comfortable(tmp_path):
    (tmp_path / "strict.toml").write_text(NO_COMFORTABLE_SPEED_TOML)
    run_busopt("speed-limit", "strict.toml", "--out", "out", cwd=tmp_path)
    result = json.loads((tmp_path / "out" / "speed_limits.json").read_text())
    assert result["roads"][0]["bands"] == []
    fig = draw_speed_limits(result)
    assert any("no comfortable speed in [2, 10] m/s" in t for t in texts_of(fig)), texts_of(fig)
    assert fig.axes[0].get_ylabel() == "peak |a| [m/s²]"
    assert "no comfortable speed" in png_info(tmp_path / "out" / "speed_limits.png")["text"]["Title"]
    # With a comfortable band the note is absent.
    road = {**result["roads"][0], "bands": [[2.0, 3.0]], "recommended_limit": 3.0}
    assert not any("no comfortable speed" in t for t in texts_of(draw_speed_limits({**result, "roads": [road]})))


# -- item 15: comfort.md states its sources -----------------------------------------------------------


@pytest.fixture(scope="module")
def comfort_run(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("comfort")
    _run_ok("comfort", "--out", "out", cwd=folder)
    return folder / "out"


def test_comfort_report_quotes_nothing_from_memory(comfort_run):
    text = (comfort_run / "comfort.md").read_text()
    assert "0.8 m seat pitch" in text
    for phrase in ("from memory", "not re-checked"):
        assert phrase not in text


# -- item 16: seat maps, crossings ---------------------------------------------------------------------


def _inside(inner, outer, tol: float = 0.5) -> bool:
    return (inner.x0 >= outer.x0 - tol and inner.x1 <= outer.x1 + tol
            and inner.y0 >= outer.y0 - tol and inner.y1 <= outer.y1 + tol)


@pytest.mark.parametrize("draw", [draw_seat_map, draw_seat_metrics])
def test_axle_names_are_inside_the_axes(comfort_run, draw):
    fig = drawn(draw(json.loads((comfort_run / "comfort.json").read_text())))
    renderer = fig.canvas.get_renderer()
    found = 0
    for ax in fig.axes:
        for text in ax.texts:
            if text.get_text() in ("front axle", "rear axle"):
                found += 1
                assert _inside(text.get_window_extent(renderer), ax.get_window_extent(renderer)), text.get_text()
    assert found >= 2


def test_iso_band_names_stay_off_the_curves(comfort_run):
    from busopt.comfort import COMFORT_BANDS

    fig = drawn(draw_seat_metrics(json.loads((comfort_run / "comfort.json").read_text())))
    renderer = fig.canvas.get_renderer()
    names = {label for _, _, label in COMFORT_BANDS}
    panel = next(ax for ax in fig.axes if "a_w" in ax.get_ylabel())
    inner = panel.get_window_extent(renderer)
    band_texts = [t for t in fig.findobj(lambda a: hasattr(a, "get_text") and a.get_text() in names)
                  if t.get_visible()]
    assert len(band_texts) >= 3
    for text in band_texts:
        box = text.get_window_extent(renderer)
        assert box.x0 >= inner.x1 - 0.5, f"{text.get_text()!r} drawn inside the a_w panel"


@pytest.fixture(scope="module")
def multi_feature_crossings():
    bus = Bus.yutong_zk6105()
    route = Route(((0.0, Hump(height=0.075, chord=3.7)), (30.0, Bump(height=0.05, length=2.0))), names=("hump", "bump"))
    seats = [0.0, 4.5, 9.0]
    return bus, route, seats, [simulate(bus, route, v, seats=seats) for v in (4.0, 8.0)]


def test_crossing_title_names_bus_road_and_model(tmp_path):
    (tmp_path / "multi.toml").write_text(MULTI_FEATURE_TOML)
    _run_ok("simulate", "multi.toml", "--out", "out", cwd=tmp_path)
    pngs = sorted((tmp_path / "out").glob("*.png"))
    assert len(pngs) >= 5
    for png in pngs:
        title = png_info(png)["text"]["Title"]
        assert "yutong-zk6105" in title and "halfcar" in title, (png.name, title)
        assert "hump@0" in title and "bump@30" in title, (png.name, title)


def test_crossing_custom_bus_is_named_by_mass_and_wheelbase(multi_feature_crossings):
    from busopt.plotting import crossing_title

    bus, route, _, results = multi_feature_crossings
    title = crossing_title(results, bus.replace(mass=15000.0), route.names)
    assert "15000 kg" in title and "L = 9 m" in title and "hump, bump" in title


def test_crossing_has_road_profile_and_seat_panels(multi_feature_crossings):
    _, _, seats, results = multi_feature_crossings
    fig = draw_crossing(results, "all", title="t")
    first = results[0]
    road = next(ax for ax in fig.axes if ax.get_ylabel().startswith("road height"))
    curves = [np.asarray(line.get_ydata(), float) for line in road.get_lines()]
    assert len(curves) == 2
    for curve, series in zip(curves, (first.road_front, first.road_rear)):
        assert curve == pytest.approx(1e3 * series)
    assert curves[0].max() == pytest.approx(75.0, abs=0.5)  # the 75 mm hump under the front wheel
    seat_axes = [ax for ax in fig.axes if ax.get_ylabel() == "seat acceleration [m/s²]"]
    assert [ax.get_title().split()[0] for ax in seat_axes] == [f"seat@{x:.1f}" for x in seats]
    for ax, x in zip(seat_axes, seats):
        lines = [line for line in ax.get_lines() if line.get_label().endswith(" m/s")]  # not the phase marks
        assert len(lines) == len(results)
        for line, res in zip(lines, results):
            assert np.asarray(line.get_ydata(), float) == pytest.approx(res.points[f"seat@{x:.1f}"].acceleration)


def test_crossing_phase_labels_are_all_shown_without_overlap(multi_feature_crossings):
    _, _, _, results = multi_feature_crossings
    first = results[0]
    labels = list(dict.fromkeys(first.phase.tolist()))
    # The short ones (2 m of a 60 m crossing) are what the old figure dropped.
    assert {"gap 1-2", "tail"} < set(labels) and len(labels) >= 7
    fig = drawn(draw_crossing(results, "all", title="t"))
    renderer = fig.canvas.get_renderer()
    phase_texts = [t for ax in fig.axes for t in ax.texts if t.get_text() in labels]
    runs = np.count_nonzero(np.r_[True, first.phase[1:] != first.phase[:-1]])
    assert len(phase_texts) == runs
    boxes = [t.get_window_extent(renderer) for t in phase_texts]
    figure_box = fig.bbox
    for k, a in enumerate(boxes):
        assert _inside(a, figure_box)
        for b in boxes[k + 1:]:
            assert not a.overlaps(b), "two phase labels overlap"


def test_phase_window_figure_breaks_lines_between_separate_runs(multi_feature_crossings):
    """A window that occurs twice (``flat`` before and between features) is not joined by a line."""
    from busopt.plotting import _broken

    _, _, _, results = multi_feature_crossings
    res = results[0]
    mask = np.zeros(res.x.size, bool)
    mask[:5] = mask[-5:] = True
    x, y = _broken(res, mask, res.points["front_axle"].acceleration)
    assert np.isnan(x).sum() == 1 and x.size == 11
