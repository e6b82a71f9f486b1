"""A picture's scans (experiments/picture_simulation.py, sensor/surveillance.py): each target
detected where it is alive and seen, the false alarms a Poisson number uniform over the region,
every scan in order of range with its labels, and each target's detections from streams of
its own. Statistical tolerances are stated where they are used."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from radar_ekf.errors import InputError
from radar_ekf.experiments.picture_simulation import checked_truth, picture_truth, simulate_picture
from radar_ekf.geometry import cartesian_to_polar
from radar_ekf.scenario.picture import load_picture, picture_from_data
from radar_ekf.sensor.surveillance import FALSE_ALARM, PADDING
from tests.conftest import SCENARIOS

CROSSING = SCENARIOS / "crossing.yaml"


@pytest.fixture(scope="module")
def batch():  # type: ignore[no-untyped-def]
    picture = load_picture(CROSSING)
    truth = checked_truth(picture, str(CROSSING))
    return picture, truth, simulate_picture(picture, truth, range(20))


def test_targets_are_detected_only_alive_and_seen_near_their_truth(batch) -> None:  # type: ignore[no-untyped-def]
    picture, truth, sims = batch
    sigmas = np.array([50.0, math.radians(0.1), math.radians(0.3)])
    for n in range(len(picture.targets)):
        mine = sims.labels == n
        steps = np.nonzero(mine)[1]
        assert truth.seen[steps, n].all()  # never outside its life or coverage
        h = cartesian_to_polar(truth.target_position[:, n] - truth.observer_position)
        residual = sims.scans[mine] - h[steps]
        residual[:, 1] = (residual[:, 1] + np.pi) % (2 * np.pi) - np.pi
        assert (np.abs(residual) < 6 * sigmas).all()  # 6 sigma: P(miss) ~ 2e-9 per value
        detected = mine.any(axis=2).sum() / (truth.seen[:, n].sum() * len(sims.seeds))
        # binomial: P_D = 0.9 over ~2 800 chances; 4 standard errors
        assert abs(detected - 0.9) < 4 * math.sqrt(0.09 / (truth.seen[:, n].sum() * len(sims.seeds)))


def test_false_alarms_are_poisson_and_uniform_over_the_region(batch) -> None:  # type: ignore[no-untyped-def]
    _, _, sims = batch
    false = sims.labels == FALSE_ALARM
    per_scan = false.sum(axis=2)
    cells = per_scan.size
    assert abs(per_scan.mean() - 20.0) < 4 * math.sqrt(20.0 / cells)  # Poisson mean 20: 4 standard errors
    assert abs(per_scan.var() - 20.0) < 4 * 20.0 * math.sqrt(2.0 / cells)  # its variance too (approximately)
    points = sims.scans[false]
    assert (points[:, 0] >= 0).all() and (points[:, 0] <= 120_000).all()
    assert (points[:, 2] >= math.radians(0.5)).all() and (points[:, 2] <= math.radians(20)).all()
    # uniform in each of range, bearing and elevation: each mean at its interval's middle within 4
    # standard errors (sd = width / sqrt(12)), and its quarters equally filled (chi-square, 3 dof,
    # below its 0.9999 quantile 21.1)
    for column, (low, high) in enumerate(
        [(0.0, 120_000.0), (-math.pi, math.pi), (math.radians(0.5), math.radians(20))]
    ):
        values = points[:, column]
        assert abs(values.mean() - (low + high) / 2) < 4 * (high - low) / math.sqrt(12 * values.size)
        quarters = np.histogram(values, bins=4, range=(low, high))[0]
        expected = values.size / 4
        assert float(((quarters - expected) ** 2 / expected).sum()) < 21.1


def test_scans_are_in_order_of_range_and_counted(batch) -> None:  # type: ignore[no-untyped-def]
    _, _, sims = batch
    assert (sims.counts == (sims.labels != PADDING).sum(axis=2)).all()
    ranges = np.where(sims.labels != PADDING, sims.scans[..., 0], 1e300)  # padding sorts last
    assert (np.diff(ranges, axis=2) >= 0).all()


def test_each_run_and_each_target_has_streams_of_its_own() -> None:
    picture = load_picture(CROSSING)
    truth = picture_truth(picture)
    alone = simulate_picture(picture, truth, [3])
    together = simulate_picture(picture, truth, [0, 3, 5])
    np.testing.assert_array_equal(alone.counts[0], together.counts[1])
    np.testing.assert_array_equal(alone.scans[0, :, : alone.scans.shape[2]][alone.labels[0] != PADDING],
                                  together.scans[1][together.labels[1] != PADDING])  # fmt: skip
    fewer = picture.model_copy(update={"targets": picture.targets[:3]})
    first_three = simulate_picture(fewer, picture_truth(fewer), [3])
    for n in range(3):  # dropping targets 3-6 leaves the detections of targets 0-2 as they were
        np.testing.assert_array_equal(first_three.scans[0][first_three.labels[0] == n],
                                      alone.scans[0][alone.labels[0] == n])  # fmt: skip


def test_a_target_the_radar_never_sees_is_refused() -> None:
    data = yaml.safe_load(CROSSING.read_text(encoding="utf-8"))
    far = copy.deepcopy(data)
    far["targets"][0].update(initial_range_m=500_000)
    picture = picture_from_data(far, "crossing.yaml")
    with pytest.raises(InputError) as caught:
        checked_truth(picture, "crossing.yaml")
    assert caught.value.path == "targets[0]" and "sees at one scan" in caught.value.line()


def test_a_trackers_costs_come_from_the_radar_and_its_region() -> None:
    """The false-alarm density is the mean count over the region's volume in (range, bearing,
    elevation); a radar that never misses is given a P_D just below 1 (a miss's cost stays finite)."""
    from radar_ekf.experiments.picture_compare import MAX_P_DETECT, tracker_settings

    picture = load_picture(CROSSING)
    settings = tracker_settings(picture.radar, picture.trackers[0])
    volume = 120_000 * 2 * math.pi * math.radians(20.0 - 0.5)
    assert settings.false_alarm_density == pytest.approx(20.0 / volume, rel=1e-12)
    assert settings.gate == pytest.approx(16.266, abs=1e-3)  # chi2_3(0.999)
    certain = picture.model_copy(update={"radar": picture.radar.model_copy(update={"p_detect": 1.0})})
    assert tracker_settings(certain.radar, picture.trackers[0]).p_detect == MAX_P_DETECT
