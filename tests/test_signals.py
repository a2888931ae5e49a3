"""The signal layouts: an obstacle report carries one point or several by name, every layout's
size is the sum of its parts, and the monitor's last fields are the ground truth's run columns."""

import math

import numpy as np
import pytest

from drake_srs.control import ArmAngleState
from drake_srs.ground_truth import RUN_COLUMNS
from drake_srs.signals import (
    MAX_TRACKED_OBJECTS,
    MONITOR_SIGNALS,
    OBSTACLE_REPORT,
    STATE_Q,
    STATE_V,
    ControllerState,
    MonitorSample,
    ObstacleReport,
    StateCommand,
)


def test_an_empty_report_has_no_frame_and_no_points():
    empty = OBSTACLE_REPORT.empty()
    assert empty.shape == (OBSTACLE_REPORT.size,)
    assert math.isnan(OBSTACLE_REPORT.header(empty).frame_time) and OBSTACLE_REPORT.header(empty).count == 0
    point = OBSTACLE_REPORT.point(empty, 0)
    assert math.isnan(point.x) and point.distance == math.inf


def test_a_report_of_several_points_keeps_the_nearest_in_order():
    report = ObstacleReport(3)
    points = np.arange(12.0).reshape(4, 3)
    vector = report.of(0.5, points, [0.1, 0.2, 0.3, 0.4])
    assert report.size == 2 + 6 * MAX_TRACKED_OBJECTS + 3 * 6 and len(report.fields) == report.size
    assert report.header(vector).frame_time == 0.5 and report.header(vector).count == 3
    for i in range(3):
        assert vector[report.position_slice(i)].tolist() == points[i].tolist()
        assert report.point(vector, i).distance == pytest.approx(0.1 * (i + 1))
    with pytest.raises(IndexError):
        report.point(vector, 3)
    few = report.of(0.5, points[:1], [0.1])
    assert report.header(few).count == 1 and math.isnan(report.point(few, 1).x)
    assert vector[report.count_index] == 3
    p_W, radius, distance, objects = report.points(vector)
    assert p_W.tolist() == points[:3].tolist() and radius.tolist() == [0.0] * 3 and objects.tolist() == [-1] * 3
    assert np.isnan(report.velocities(vector)).all() and np.isnan(report.centroids(vector)).all()
    with pytest.raises(ValueError):
        ObstacleReport(0)


def test_a_report_carries_radii_each_points_obstacle_and_the_tracked_centroids():
    report = ObstacleReport(3)
    vector = report.of(0.1, [[1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0]], [0.3, 0.5, 0.6], radii=[0.04, 0.05, 0.0],
                       objects=[1, -1, 0], centroids_W=[[1.5, 0, 0], [2.5, 0, 0]])
    p_W, radius, distance, objects = report.points(vector)
    assert radius.tolist() == [0.04, 0.05, 0.0] and objects.tolist() == [1, -1, 0]
    assert distance.tolist() == [0.3, 0.5, 0.6]
    centroids = report.centroids(vector)
    assert centroids.shape == (MAX_TRACKED_OBJECTS, 3) and centroids[:2].tolist() == [[1.5, 0, 0], [2.5, 0, 0]]
    assert np.isnan(centroids[2:]).all()
    vector[report.velocity_index[1]] = [0.0, 1.0, 0.0]
    assert report.header(vector).vy_1 == 1.0 and np.isnan(report.velocities(vector)[0]).all()
    beyond = report.of(0.1, [[1.0, 0, 0]], [0.3], objects=[MAX_TRACKED_OBJECTS])  # an obstacle past the capacity
    assert report.points(beyond)[3].tolist() == [-1]


def test_the_views_write_through_to_the_vector():
    vector = OBSTACLE_REPORT.empty()
    OBSTACLE_REPORT.point(vector, 0).z = 1.25
    assert vector[OBSTACLE_REPORT.position_slice(0)][2] == 1.25


def test_layout_sizes():
    assert len(StateCommand.get_fields()) == 14 and STATE_Q == slice(0, 7) and STATE_V == slice(7, 14)
    assert len(ControllerState.get_fields()) == len(ArmAngleState._fields) + 16 + 2
    assert len(MonitorSample.get_fields()) == sum(len(fields) for fields in MONITOR_SIGNALS.values())
    assert len(MONITOR_SIGNALS["obstacle_W"]) == OBSTACLE_REPORT.size


def test_the_monitor_records_the_run_columns_last_by_their_names():
    assert tuple(MonitorSample.get_fields()[-len(RUN_COLUMNS):]) == RUN_COLUMNS
