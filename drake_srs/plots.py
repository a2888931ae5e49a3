"""The pictures of a run, from its ground-truth table (drake_srs.ground_truth.columns): plots.png
(run_figure: each protected link's clearance against the stand-off d_st and contact, the
obstacle distance the robot module is shown against the truth, the arm angle ψ with the
protective stops, the intrusion, the flange error) and compare.png (compare_figure: the
least clearance and ψ of a run with avoidance and of the same scenario without).

The figures are matplotlib Figures drawn on the Agg canvas, without pyplot (no global state,
no display): build one, inspect it, or save it with write_figure."""

from __future__ import annotations

import os
import secrets
from pathlib import Path

import numpy as np

from drake_srs.ground_truth import COLUMNS, RUN_COLUMNS
from drake_srs.kinematics import PA10, elbow_position

PROTECTED_LINKS = (("S3", "upper arm"), ("E1", "elbow"), ("E2", "forearm"), ("W1", "wrist"), ("W2", "hand"))
"""The links whose clearance plots.png draws, each in its own colour (LINK_NAMES' names)."""
LINK_COLOURS = {"S3": "tab:blue", "E1": "tab:orange", "E2": "tab:green", "W1": "tab:purple", "W2": "tab:brown"}
LINK_STYLES = {"S3": "-", "E1": "-", "E2": (0, (5, 3)), "W1": "-", "W2": (0, (5, 3))}
"""Dashes for the links whose curves often lie on a neighbour's (the forearm's on the upper
arm's when the obstacle is at the elbow): both stay visible."""
MIN_COLOUR, STAND_OFF_COLOUR, CONTACT_COLOUR = "black", "tab:gray", "tab:red"
STOP_COLOUR, WATCHDOG_COLOUR = "tab:orange", "tab:gray"
BLIND_COLOUR = "tab:red"
FLANGE_FLOOR_MM = 1.0
"""The flange-error panel shows at least 0 to this (mm, mrad): numeric noise (1e-14 m) stays a
flat line at 0 instead of being autoscaled into a multiplier."""

TITLES = {
    "clearance": "Clearance of each link to the nearest object (ground truth)",
    "seen": "Elbow: the obstacle distance the robot module is shown vs the truth",
    "psi": "Arm angle ψ",
    "intrusion": "Intrusion into the safety zone (C_f: how far short of the clearance the law requires)",
    "flange": "Flange error against the task",
}
"""Each panel's title (plots.png's panels are these, in this order; a panel without data is left out)."""
COMPARE_TITLES = {"clearance": "Least clearance of any link (ground truth)", "psi": "Arm angle ψ (actual)"}


def table_columns(data: np.ndarray) -> dict[str, np.ndarray]:
    """The table's rows by name: ground_truth.COLUMNS from the top, RUN_COLUMNS from the bottom
    when the table has them (the per-object rows between are not needed here)."""
    data = np.asarray(data, dtype=float)
    column = dict(zip(COLUMNS, data))
    if len(data) >= len(COLUMNS) + len(RUN_COLUMNS):
        column.update(zip(RUN_COLUMNS, data[len(data) - len(RUN_COLUMNS):]))
    return column


def intervals(times: np.ndarray, raised: np.ndarray) -> list[tuple[float, float]]:
    """The [start, end) time intervals where raised is true; each sample stands until the
    next one (the last for one median sample period)."""
    times, raised = np.asarray(times, dtype=float), np.asarray(raised, dtype=bool)
    if len(times) == 0 or not raised.any():
        return []
    period = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    ends = np.append(times[1:], times[-1] + period)
    edges = np.diff(raised.astype(int), prepend=0, append=0)
    starts, stops = np.flatnonzero(edges > 0), np.flatnonzero(edges < 0) - 1
    return [(float(times[a]), float(ends[b])) for a, b in zip(starts, stops)]


def _shade(axis, spans, colour: str, label: str, alpha: float = 0.18) -> None:
    for k, (start, end) in enumerate(spans):
        axis.axvspan(start, end, color=colour, alpha=alpha, lw=0, label=label if k == 0 else None)


def _finite(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    return np.where(np.isfinite(values), values, np.nan)


def seen_elbow_distance(column: dict) -> np.ndarray:
    """The elbow's clearance as the robot module is shown it: |first reported point − elbow
    centre| − d_r (the paper's eq 7 distance; PA10's arm-link radius), NaN where nothing was
    reported."""
    q = np.column_stack([column[f"q_{joint}_rad"] for joint in PA10.joint_names])
    seen = np.column_stack([column["seen_x_m"], column["seen_y_m"], column["seen_z_m"]])
    distance = np.linalg.norm(seen - elbow_position(PA10, q), axis=1) - PA10.arm_link_radius
    return np.where(column["seen"] > 0.5, distance, np.nan)


def is_blind(column: dict) -> bool:
    """A run whose controller was shown nothing: no obstacle ever seen, no finite non-zero intrusion."""
    intrusion = column["intrusion_m"]
    return not (column["seen"] > 0.5).any() and not (np.isfinite(intrusion) & (intrusion != 0)).any()


def _plain(axis) -> None:
    """No offset or multiplier text on the y axis: the tick labels are the values."""
    axis.ticklabel_format(axis="y", style="plain", useOffset=False)


def _clearance_panel(axis, times, column, d_st) -> None:
    axis.plot(times, _finite(column["min_clearance_m"]), color=MIN_COLOUR, lw=4.0, alpha=0.45, zorder=1,
              label="minimum over links")  # under the links' curves, which stay visible on it
    for link, name in PROTECTED_LINKS:
        axis.plot(times, _finite(column[f"clearance_{link}_m"]), color=LINK_COLOURS[link], ls=LINK_STYLES[link],
                  lw=1.3, zorder=2, label=f"{name} ({link})")
    if d_st is not None:
        axis.axhline(d_st, color=STAND_OFF_COLOUR, ls="--", lw=1.2, label=f"stand-off d_st = {d_st:.2f} m")
    axis.axhline(0.0, color=CONTACT_COLOUR, ls="--", lw=1.2, label="contact (0 m)")
    _shade(axis, intervals(times, column["min_clearance_m"] <= 0.0), CONTACT_COLOUR, "in contact", alpha=0.25)
    axis.set_ylabel("clearance (m)")
    _plain(axis)


def _seen_panel(axis, times, column, d_st) -> None:
    axis.plot(times, _finite(column["elbow_clearance_m"]), color=LINK_COLOURS["E1"], lw=1.6,
              label="elbow (E1) clearance, true")
    axis.plot(times, seen_elbow_distance(column), color="tab:cyan", lw=1.4, drawstyle="steps-post",
              label="as shown to the robot module: |first reported\npoint − elbow centre| − d_r (gaps: nothing seen)")
    if d_st is not None:
        axis.axhline(d_st, color=STAND_OFF_COLOUR, ls="--", lw=1.2, label=f"stand-off d_st = {d_st:.2f} m")
    axis.axhline(0.0, color=CONTACT_COLOUR, ls="--", lw=1.2)
    axis.set_ylabel("elbow to obstacle (m)")
    _plain(axis)


def _psi_panel(axis, times, column) -> None:
    axis.plot(times, column["psi_rad"], color="tab:blue", lw=1.6, label="ψ actual")
    axis.plot(times, column["psi_command_rad"], color="tab:orange", ls="--", lw=1.2, label="ψ commanded")
    if "protective_stop" in column:
        _shade(axis, intervals(times, column["protective_stop"] > 0.5), STOP_COLOUR, "protective stop", alpha=0.25)
    if "watchdog_tripped" in column:
        _shade(axis, intervals(times, column["watchdog_tripped"] > 0.5), WATCHDOG_COLOUR, "camera watchdog tripped")
    axis.set_ylabel("arm angle (rad)")
    _plain(axis)


def _intrusion_panel(axis, times, column) -> None:
    axis.plot(times, _finite(column["intrusion_m"]) * 1e3, color="tab:purple", lw=1.2, label="intrusion C_f")
    axis.axhline(0.0, color="k", lw=0.8)
    axis.set_ylabel("intrusion (mm)\n(> 0: in the zone)")
    _plain(axis)


def _flange_panel(axis, times, column) -> None:
    position = _finite(column["ee_position_error_m"]) * 1e3
    orientation = _finite(column["ee_orientation_error_rad"]) * 1e3
    axis.plot(times, position, color="tab:blue", lw=1.2, label="position (mm)")
    axis.plot(times, orientation, color="tab:green", lw=1.2, label="orientation (mrad)")
    largest = np.nanmax(np.concatenate([position, orientation, [0.0]]))
    axis.set_ylim(0.0, max(FLANGE_FLOOR_MM, 1.1 * float(largest)))
    axis.set_ylabel("flange error\n(mm, mrad)")
    _plain(axis)


def _new_figure(panels: int, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, height), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(panels, 1, sharex=True, squeeze=False)[:, 0]
    return figure, list(axes)


def run_figure(times: np.ndarray, data: np.ndarray, title: str, d_st: float | None = None,
               avoidance: bool | None = None):
    """plots.png's figure of one run (data: the ground-truth table, ground_truth.columns): the
    panels of TITLES, in that order, each titled so; the seen and intrusion panels only for a
    run whose controller was shown something (avoidance None: decided from the table,
    is_blind), the figure's title then saying "no avoidance". d_st: the stand-off line
    (None: none)."""
    times = np.asarray(times, dtype=float)
    column = table_columns(data)
    blind = is_blind(column) if avoidance is None else not avoidance
    seen_any = bool((column["seen"] > 0.5).any())
    panels = ["clearance"]
    if not blind and seen_any:
        panels.append("seen")
    panels.append("psi")
    if not blind and np.isfinite(column["intrusion_m"]).any():
        panels.append("intrusion")
    panels.append("flange")
    figure, axes = _new_figure(len(panels), 2.6 * len(panels) + 0.8)
    draw = {"clearance": lambda axis: _clearance_panel(axis, times, column, d_st),
            "seen": lambda axis: _seen_panel(axis, times, column, d_st),
            "psi": lambda axis: _psi_panel(axis, times, column),
            "intrusion": lambda axis: _intrusion_panel(axis, times, column),
            "flange": lambda axis: _flange_panel(axis, times, column)}
    for name, axis in zip(panels, axes):
        draw[name](axis)
        axis.set_title(TITLES[name], fontsize=10, loc="left")
        axis.grid(True, alpha=0.3)
        axis.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)
    axes[-1].set_xlabel("time (s)")
    state = ("no avoidance (the controller is shown nothing)" if blind else
             "avoidance on" + ("" if seen_any else ", the camera reported nothing"))
    figure.suptitle(f"{title}: {state}", fontsize=12)
    return figure


def compare_figure(on: tuple[np.ndarray, np.ndarray], off: tuple[np.ndarray, np.ndarray], title: str,
                   d_st: float | None = None):
    """compare.png's figure: the least clearance of any link and ψ of a run with avoidance
    (on: its times and table) and of the same scenario without (off), overlaid."""
    figure, axes = _new_figure(2, 6.4)
    runs = (("with avoidance", "tab:blue", on), ("without avoidance", BLIND_COLOUR, off))
    for label, colour, (times, data) in runs:
        column = table_columns(data)
        least = float(np.nanmin(_finite(column["min_clearance_m"]))) if len(times) else float("nan")
        axes[0].plot(times, _finite(column["min_clearance_m"]), color=colour, lw=2.0,
                     label=f"{label} (least {least * 1e3:.0f} mm)")
        axes[1].plot(times, column["psi_rad"], color=colour, lw=1.6, label=label)
    if d_st is not None:
        axes[0].axhline(d_st, color=STAND_OFF_COLOUR, ls="--", lw=1.2, label=f"stand-off d_st = {d_st:.2f} m")
    axes[0].axhline(0.0, color=CONTACT_COLOUR, ls="--", lw=1.2, label="contact (0 m)")
    off_column = table_columns(off[1])
    _shade(axes[0], intervals(off[0], off_column["min_clearance_m"] <= 0.0), CONTACT_COLOUR,
           "without avoidance: in contact", alpha=0.2)
    axes[0].set_ylabel("clearance (m)")
    axes[1].set_ylabel("arm angle (rad)")
    axes[1].set_xlabel("time (s)")
    for name, axis in zip(COMPARE_TITLES, axes):
        axis.set_title(COMPARE_TITLES[name], fontsize=10, loc="left")
        axis.grid(True, alpha=0.3)
        _plain(axis)
        axis.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)
    figure.suptitle(f"{title}: with and without avoidance", fontsize=12)
    return figure


def write_figure(figure, path: str | Path, dpi: int = 110, staging_dir: str | Path | None = None) -> Path:
    """Saves the figure (its format by path's suffix) whole or not at all, and returns path: into
    a hidden file in staging_dir (path's folder by default; it must be on the same filesystem),
    then renamed over path. A run folder's own figures stage outside it, so that not even a
    killed process leaves a stray file in it."""
    path = Path(path)
    staging = Path(staging_dir or path.parent) / f".{path.stem}.{secrets.token_hex(4)}{path.suffix}"  # the umask's mode
    try:
        figure.savefig(staging, dpi=dpi)
        os.replace(staging, path)
    finally:
        staging.unlink(missing_ok=True)
    return path
