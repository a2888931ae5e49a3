"""plots.png and compare.png explain themselves (issue 12 item 4): one panel per question, titled;
each protected link's clearance in its own colour with its name, the least of them thick, the
stand-off d_st and contact as dashed lines, contact shaded; the obstacle distance the robot
module is shown beside the truth; ψ with the protective stops shaded; the flange error in mm
with a floor on its range, so numeric noise never becomes a "1e-14" multiplier; a blind run
without the empty panels, its title saying "no avoidance"; `simulate --compare`.

The figures are inspected as matplotlib Figures (drake_srs.plots, Agg canvas) built from
hand-made tables; one short run goes through the command line (0.1 s, camera in this process).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.image import imread

from drake_srs.ground_truth import columns
from drake_srs.kinematics import PA10, elbow_position
from drake_srs.plots import (FLANGE_FLOOR_MM, PROTECTED_LINKS, TITLES, compare_figure, intervals, run_figure,
                             seen_elbow_distance, table_columns, write_figure)
from drake_srs.report import write_plots

N = 201
TIMES = 0.005 * np.arange(N)
D_ST = 0.15
OBJECTS = ("hand", "table")


def table(blind: bool = False) -> np.ndarray:
    """A run's table (ground_truth.columns(OBJECTS)), 1 s at 5 ms: the links 0.1 m apart from
    0.3 m down, the elbow's dipping below 0 (contact) from 0.4 s to 0.6 s; the arm at q = 0;
    with avoidance a point seen 0.4 m beyond the elbow from 0.2 s on, an intrusion and a
    protective stop from 0.5 to 0.7 s; blind: nothing seen, no intrusion (NaN). The flange
    error is numeric noise (1e-14 m)."""
    names = columns(OBJECTS)
    data = np.zeros((len(names), N))
    row = {name: data[i] for i, name in enumerate(names)}
    for k, (link, _) in enumerate(PROTECTED_LINKS):
        row[f"clearance_{link}_m"][:] = 0.3 + 0.1 * k
    row["clearance_E1_m"][:] = 0.3 - 0.5 * np.sin(np.pi * TIMES) ** 4
    contact = (TIMES >= 0.4) & (TIMES < 0.6)
    row["clearance_E1_m"][:] = np.where(contact, -0.01, np.maximum(row["clearance_E1_m"], 0.01))
    row["elbow_clearance_m"][:] = row["clearance_E1_m"]
    row["min_clearance_m"][:] = np.min([row[f"clearance_{link}_m"] for link, _ in PROTECTED_LINKS], axis=0)
    row["ee_position_error_m"][:] = 1e-14 * (1 + np.sin(40 * TIMES))
    row["ee_orientation_error_rad"][:] = 2e-14 * (1 + np.cos(30 * TIMES))
    row["psi_rad"][:] = row["psi_command_rad"][:] = 0.0 if blind else -0.8 * TIMES
    row["task_time_s"][:] = TIMES
    row["threatened_link"][:] = -1
    if blind:
        row["intrusion_m"][:] = np.nan
        row["seen_x_m"][:] = row["seen_y_m"][:] = row["seen_z_m"][:] = np.nan
    else:
        seen = TIMES >= 0.2
        elbow = elbow_position(PA10, np.zeros(7))
        row["seen"][:] = seen
        for axis, value in zip("xyz", elbow + [0.4, 0.0, 0.0]):
            row[f"seen_{axis}_m"][:] = np.where(seen, value, np.nan)
        row["intrusion_m"][:] = np.maximum(0.0, 0.2 - row["elbow_clearance_m"])
        row["protective_stop"][:] = (TIMES >= 0.5) & (TIMES < 0.7)
    return data


def panels(figure) -> dict:
    return {axis.get_title(loc="left"): axis for axis in figure.axes}


def labelled(axis) -> dict:
    return {line.get_label(): line for line in axis.get_lines() if not line.get_label().startswith("_")}


@pytest.fixture(scope="module")
def avoided():
    return run_figure(TIMES, table(), "a scenario", d_st=D_ST, avoidance=True)


@pytest.fixture(scope="module")
def blind():
    return run_figure(TIMES, table(blind=True), "a scenario", d_st=D_ST, avoidance=False)


def test_a_run_with_avoidance_has_every_panel_in_order(avoided):
    assert [axis.get_title(loc="left") for axis in avoided.axes] == list(TITLES.values())
    assert "avoidance on" in avoided.get_suptitle() and "a scenario" in avoided.get_suptitle()
    assert avoided.axes[-1].get_xlabel() == "time (s)"


def test_each_protected_link_has_its_own_colour_and_name(avoided):
    lines = labelled(panels(avoided)[TITLES["clearance"]])
    link_lines = [line for label, line in lines.items() if any(f"({link})" in label for link, _ in PROTECTED_LINKS)]
    assert len(link_lines) == len(PROTECTED_LINKS)
    for link, name in PROTECTED_LINKS:
        assert f"{name} ({link})" in lines
        np.testing.assert_array_equal(lines[f"{name} ({link})"].get_ydata(), table_columns(table())[f"clearance_{link}_m"])
    assert len({to_rgba(line.get_color()) for line in link_lines}) == len(PROTECTED_LINKS)
    least = lines["minimum over links"]
    assert least.get_linewidth() > 2 * max(line.get_linewidth() for line in link_lines)
    np.testing.assert_array_equal(least.get_ydata(), table_columns(table())["min_clearance_m"])


def test_the_stand_off_and_contact_are_dashed_lines_at_their_heights(avoided, blind):
    for figure in (avoided, blind):
        lines = labelled(panels(figure)[TITLES["clearance"]])
        stand_off = lines[f"stand-off d_st = {D_ST:.2f} m"]
        assert np.all(np.asarray(stand_off.get_ydata()) == D_ST) and stand_off.get_linestyle() == "--"
        contact = lines["contact (0 m)"]
        assert np.all(np.asarray(contact.get_ydata()) == 0.0) and contact.get_linestyle() == "--"
    no_line = run_figure(TIMES, table(), "a scenario")  # no d_st given: no stand-off line
    assert not any(label.startswith("stand-off") for label in labelled(no_line.axes[0]))


def _span_extents(axis, label):
    """[(x0, x1)] of the axvspans of the legend entry `label` (the first carries the label,
    the others of the same colour follow it unlabelled)."""
    patches = list(axis.patches)
    first = next(i for i, patch in enumerate(patches) if patch.get_label() == label)
    colour = patches[first].get_facecolor()
    group = [patches[first]] + [patch for patch in patches[first + 1:]
                                if patch.get_label().startswith("_") and patch.get_facecolor() == colour]
    return [(patch.get_x(), patch.get_x() + patch.get_width()) for patch in group]  # Rectangles (matplotlib ≥ 3.9)


def test_contact_and_protective_stops_are_shaded(avoided):
    clearance, psi = panels(avoided)[TITLES["clearance"]], panels(avoided)[TITLES["psi"]]
    assert _span_extents(clearance, "in contact") == [pytest.approx((0.4, 0.6))]
    assert _span_extents(psi, "protective stop") == [pytest.approx((0.5, 0.7))]
    lines = labelled(psi)
    assert "ψ actual" in lines and "ψ commanded" in lines


def test_intervals_each_sample_standing_until_the_next():
    times = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    assert intervals(times, [1, 1, 0, 0, 1]) == [(0.0, 0.2), pytest.approx((0.4, 0.5))]
    assert intervals(times, [0, 0, 0, 0, 0]) == [] and intervals([], []) == []


def test_the_seen_distance_is_the_reported_point_from_the_elbow_less_d_r(avoided):
    column = table_columns(table())
    seen = seen_elbow_distance(column)
    assert np.isnan(seen[TIMES < 0.2]).all()
    assert seen[TIMES >= 0.2] == pytest.approx(0.4 - PA10.arm_link_radius)
    lines = labelled(panels(avoided)[TITLES["seen"]])
    shown = next(line for label, line in lines.items() if label.startswith("as shown to the robot module"))
    np.testing.assert_array_equal(shown.get_ydata(), seen)
    np.testing.assert_array_equal(lines["elbow (E1) clearance, true"].get_ydata(), column["elbow_clearance_m"])


def test_a_blind_run_has_no_empty_panel_and_says_no_avoidance(blind):
    titles = [axis.get_title(loc="left") for axis in blind.axes]
    assert titles == [TITLES["clearance"], TITLES["psi"], TITLES["flange"]]
    assert "no avoidance" in blind.get_suptitle()
    for axis in blind.axes:  # every panel draws something
        assert any(np.isfinite(np.asarray(line.get_ydata(), dtype=float)).any() for line in axis.get_lines())
    # Decided from the table when not told: nothing seen, no intrusion.
    assert [axis.get_title(loc="left") for axis in run_figure(TIMES, table(blind=True), "x").axes] == titles
    assert "no avoidance" in run_figure(TIMES, table(blind=True), "x").get_suptitle()


@pytest.mark.parametrize("run", ["avoided", "blind"])
def test_numeric_noise_in_the_flange_error_gets_no_multiplier(run, request):
    figure = request.getfixturevalue(run)
    figure.canvas.draw()
    for axis in figure.axes:
        for ticks in (axis.xaxis, axis.yaxis):
            assert ticks.get_offset_text().get_text() == "", (axis.get_title(loc="left"), ticks.get_offset_text())
    flange = panels(figure)[TITLES["flange"]]
    low, high = flange.get_ylim()
    assert low == 0.0 and high >= FLANGE_FLOOR_MM  # 1e-11 mm is a flat line at 0, not the whole panel
    assert "mm" in flange.get_ylabel() and "position (mm)" in labelled(flange)


def test_a_large_flange_error_still_fits():
    data = table()
    data[columns(OBJECTS).index("ee_position_error_m")] = 0.012  # 12 mm
    flange = panels(run_figure(TIMES, data, "x", d_st=D_ST))[TITLES["flange"]]
    assert flange.get_ylim()[1] >= 12.0


def test_write_plots_writes_a_png(tmp_path):
    path = tmp_path / "plots.png"
    write_plots(path, TIMES, table(), "a scenario", d_st=D_ST, avoidance=True)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not_blank(path)


def test_compare_figure_overlays_both_runs():
    figure = compare_figure((TIMES, table()), (TIMES, table(blind=True)), "a scenario", d_st=D_ST)
    clearance, psi = figure.axes
    labels = labelled(clearance)
    with_label = next(label for label in labels if label.startswith("with avoidance"))
    without_label = next(label for label in labels if label.startswith("without avoidance"))
    assert to_rgba(labels[with_label].get_color()) != to_rgba(labels[without_label].get_color())
    assert np.all(np.asarray(labels[f"stand-off d_st = {D_ST:.2f} m"].get_ydata()) == D_ST)
    assert {label.split(" (")[0] for label in labelled(psi)} == {"with avoidance", "without avoidance"}
    assert "with and without avoidance" in figure.get_suptitle()


def not_blank(path) -> bool:
    """Some pixels of the picture are not white."""
    pixels = imread(path)[..., :3]
    return bool((pixels < 0.9).any())


# --- simulate --compare ------------------------------------------------------------------------

SHORT = ["--set", "duration_s=0.1", "--no-replay", "--quiet", "--camera-in-process"]


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    from drake_srs.cli import main

    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_compare_writes_the_avoidance_run_and_compare_png(capsys, tmp_path):
    out = tmp_path / "run"
    code, stdout, err = run_cli(capsys, "simulate", "--compare", *SHORT, "--out", out)
    assert code == 0, err
    assert sorted(path.name for path in out.iterdir()) == sorted(
        ["compare.png", "metrics.json", "plots.png", "timeseries.csv",
         "system.svg" if (out / "system.svg").exists() else "system.dot"])
    assert not_blank(out / "compare.png") and not_blank(out / "plots.png")
    written = json.loads((out / "metrics.json").read_text())
    assert written["avoidance"] is True and written["duration_s"] == pytest.approx(0.1)
    summary = json.loads(stdout[: stdout.rindex("}") + 1])  # the avoidance run's summary, as without --compare
    assert summary["min_clearance_m"] == pytest.approx(written["min_clearance_m"])
    assert str(out / "compare.png") in stdout
    both = next(line for line in stdout.splitlines() if line.startswith("min clearance:"))
    assert f"{written['min_clearance_m']:.4f} m with avoidance" in both and "without avoidance" in both
    # Run again into the same folder: the earlier compare.png is replaced with the rest, nothing left beside it.
    code, stdout, err = run_cli(capsys, "simulate", "--compare", *SHORT, "--out", out)
    assert code == 0, err
    assert (out / "compare.png").is_file() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.fixture
def fake_runs(monkeypatch):
    """simulation.run and simulate replaced: the blind run touches (min clearance -0.02 m), the
    avoidance run's collision is `fake_runs["collision"]`; simulate writes metrics.json and
    timeseries.csv. Records the scenarios run."""
    import drake_srs.simulation
    from drake_srs.report import write_timeseries
    from drake_srs.simulation import Run

    calls = {"collision": False, "run": [], "simulate": []}

    def run(scenario, **options):
        calls["run"].append((scenario, options))
        return Run({"min_clearance_m": -0.02}, TIMES, table(blind=True), None)

    def simulate(scenario, out_dir, **options):
        calls["simulate"].append((scenario, options))
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        write_timeseries(out_dir / "timeseries.csv", TIMES, table(), OBJECTS)
        (out_dir / "metrics.json").write_text("{}")
        collision = calls["collision"]
        from drake_srs.cli import SUMMARY_KEYS

        return {**{key: None for key in SUMMARY_KEYS}, "collision": collision,
                "min_clearance_m": -0.01 if collision else 0.05,
                "files": [str(out_dir / "metrics.json"), str(out_dir / "timeseries.csv")]}

    monkeypatch.setattr(drake_srs.simulation, "run", run)
    monkeypatch.setattr(drake_srs.simulation, "simulate", simulate)
    return calls


@pytest.mark.parametrize("collision", [False, True])
def test_compare_check_looks_at_the_avoidance_run(capsys, fake_runs, tmp_path, collision):
    fake_runs["collision"] = collision
    code, stdout, err = run_cli(capsys, "simulate", "--compare", "--check", "--quiet", "--out", tmp_path / "run")
    assert code == (1 if collision else 0), err  # the blind run's contact is what --compare is for
    assert ("contact" in err) == collision
    (blind, blind_options), = fake_runs["run"]
    (avoiding, options), = fake_runs["simulate"]
    assert blind.avoidance is False and blind_options["camera"] == "off"
    assert avoiding.avoidance is True and avoiding.name == blind.name
    assert options["camera"] == "worker" and options["replay"] is True
    assert "-0.0200 m without avoidance (contact)" in stdout
    assert not_blank(tmp_path / "run" / "compare.png")
    assert run_cli(capsys, "simulate", "--compare", "--quiet", "--out", tmp_path / "run")[0] == 0  # no --check: 0


def test_compare_with_no_avoidance_is_a_usage_error(capsys, fake_runs, tmp_path):
    code, stdout, err = run_cli(capsys, "simulate", "--compare", "--no-avoidance", "--out", tmp_path / "run")
    assert code == 2 and "--no-avoidance" in err and not fake_runs["run"] and not (tmp_path / "run").exists()


def test_compare_refuses_a_foreign_folder_before_either_run(capsys, fake_runs, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("not a run's")
    (out / "compare.png").write_bytes(b"an earlier comparison")
    code, stdout, err = run_cli(capsys, "simulate", "--compare", "--quiet", "--out", out)
    assert code == 2 and "notes.txt" in err and "Traceback" not in err, err
    assert not fake_runs["run"] and not fake_runs["simulate"]
    assert sorted(path.name for path in out.iterdir()) == ["compare.png", "notes.txt"]  # as it was
    assert (out / "compare.png").read_bytes() == b"an earlier comparison"
    assert [path.name for path in tmp_path.iterdir()] == ["mine"]


def test_write_figure_replaces_the_file_whole_or_leaves_it(tmp_path):
    """A figure that fails to save leaves the earlier file as it was and no staging file; one
    staged elsewhere leaves nothing there either."""
    figure = run_figure(TIMES, table(), "t", d_st=D_ST, avoidance=True)
    path = write_figure(figure, tmp_path / "plots.png")
    before = path.read_bytes()
    figure.savefig = lambda *args, **kwargs: (_ for _ in ()).throw(OSError("disk full"))
    with pytest.raises(OSError, match="disk full"):
        write_figure(figure, path)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["plots.png"]
    staging = tmp_path / "staging"
    staging.mkdir()
    write_figure(run_figure(TIMES, table(), "t", d_st=D_ST, avoidance=True), tmp_path / "again.png", staging_dir=staging)
    assert not_blank(tmp_path / "again.png") and not list(staging.iterdir())
