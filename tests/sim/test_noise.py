"""Noise models: the text form, each model's statistics with a fixed seed, specular misses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.maps.model import rectangle
from core.robots import RobotSpec
from core.sim import SimConfig, Simulator, SonarNoise, parse_noise
from core.sim.noise import apply_noise
from core.types import Pose2D
from tests.sim.conftest import open_map, wall_at_x

N = 40_000
TRUE_M = 2.0


def _readings(noise: SonarNoise, seed: int = 3) -> np.ndarray:
    return apply_noise(
        np.full(N, TRUE_M),
        np.ones(N, dtype=bool),
        None,
        noise,
        np.random.default_rng(seed),
        0.1,
        5.0,
    )


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("none", SonarNoise()),
        ("", SonarNoise()),
        ("thesis", SonarNoise("multiplicative", 0.5)),
        ("mult:0.5", SonarNoise("multiplicative", 0.5)),
        ("add:0.05", SonarNoise("additive", 0.05)),
        ("dropout:0.1", SonarNoise(dropout_prob=0.1)),
        (
            "mult:0.1,dropout:0.02,specular:70",
            SonarNoise("multiplicative", 0.1, 0.02, math.radians(70.0)),
        ),
        (" Specular:45 , ADD:0.2 ", SonarNoise("additive", 0.2, 0.0, math.radians(45.0))),
    ],
)
def test_parse_noise_accepts_the_documented_forms(text: str, expected: SonarNoise) -> None:
    assert parse_noise(text) == expected


@pytest.mark.parametrize(
    "text",
    [
        "gauss:0.1",
        "mult",
        "mult:abc",
        "mult:nan",
        "add:0.1,mult:0.2",
        "dropout:0.1,dropout:0.2",
        "dropout:1.5",
        "specular:120",
        "add:-0.1",
        "mult:0.1;dropout:0.1",
    ],
)
def test_parse_noise_rejects_bad_specs_and_lists_the_accepted_forms(text: str) -> None:
    with pytest.raises(ValueError, match="accepted forms") as err:
        parse_noise(text)
    assert "mult:" in str(err.value) and "thesis" in str(err.value)


@given(st.text(max_size=30))
def test_parse_noise_never_fails_other_than_with_value_error(text: str) -> None:
    try:
        noise = parse_noise(text)
    except ValueError:
        return
    assert isinstance(noise, SonarNoise)


def test_no_noise_gives_the_true_ranges_without_drawing() -> None:
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    true = np.array([0.05, 1.0, 4.9, 3.0])
    echo = np.array([True, True, True, False])
    out = apply_noise(true, echo, None, SonarNoise(), rng, 0.1, 5.0)
    np.testing.assert_array_equal(out, [0.1, 1.0, 4.9, 5.0])
    assert rng.bit_generator.state == state


def test_multiplicative_noise_is_an_unbiased_factor() -> None:
    out = _readings(SonarNoise("multiplicative", 0.2))
    assert out.mean() == pytest.approx(TRUE_M, rel=0.01)
    assert out.std() == pytest.approx(0.2 * TRUE_M, rel=0.03)


def test_additive_noise_has_sigma_in_metres() -> None:
    out = _readings(SonarNoise("additive", 0.05))
    assert out.mean() == pytest.approx(TRUE_M, abs=0.002)
    assert out.std() == pytest.approx(0.05, rel=0.03)


def test_dropouts_read_max_range_at_the_given_rate() -> None:
    out = _readings(SonarNoise(dropout_prob=0.1))
    lost = out == 5.0
    assert lost.mean() == pytest.approx(0.1, abs=0.01)
    assert (out[~lost] == TRUE_M).all()


def test_noise_never_leaves_the_sonar_range_and_spares_missing_echoes() -> None:
    true = np.full(N, 1.0)
    echo = np.arange(N) % 2 == 0
    out = apply_noise(
        true, echo, None, SonarNoise("multiplicative", 2.0), np.random.default_rng(1), 0.1, 5.0
    )
    assert out.min() >= 0.1 and out.max() <= 5.0
    assert (out[~echo] == 5.0).all()
    assert (out[echo] == 0.1).any() and (out[echo] < 5.0).any()


def test_thesis_noise_in_the_simulator_scatters_about_the_true_range(p3at: RobotSpec) -> None:
    sim = Simulator(
        open_map(wall_at_x(2.0)),
        p3at,
        Pose2D(0.0, 0.0, 0.0),
        SimConfig(noise=parse_noise("thesis")),
    )
    true_m = (2.0 - p3at.sonars[3].x_m) / math.cos(math.radians(5.0))
    front = np.array([sim.sense().ranges_m[3] for _ in range(3000)])
    # N(1, 0.5^2) factor on ~1.76 m, clipped at 0.1 m below (3% of draws): close to unbiased.
    assert np.median(front) == pytest.approx(true_m, rel=0.03)
    assert front.mean() == pytest.approx(true_m, rel=0.04)
    assert front.std() == pytest.approx(0.5 * true_m, rel=0.08)
    assert front.min() == p3at.sonar_min_range_m


def test_specular_misses_at_grazing_incidence(p3at: RobotSpec) -> None:
    # A long wall 1 m to the left, parallel to the heading. Sonar axes meet its normal at
    # 0 (sonar 0, 90 deg), 40 (sonar 1, 50 deg), 60 (sonar 2, 30 deg), 80 deg (sonar 3, 10 deg).
    world = open_map(rectangle(-15.0, 1.0, 15.0, 1.2), half_size_m=20.0)
    start = Pose2D(0.0, 0.0, 0.0)
    plain = Simulator(world, p3at, start).sense().ranges_m
    glancing = (
        Simulator(world, p3at, start, SimConfig(noise=parse_noise("specular:70"))).sense().ranges_m
    )
    assert (plain[:4] < p3at.sonar_max_range_m).all()
    np.testing.assert_array_equal(glancing[:3], plain[:3])
    assert glancing[3] == p3at.sonar_max_range_m
    # Head-on beams never glance off.
    strict = Simulator(world, p3at, start, SimConfig(noise=parse_noise("specular:30")))
    strict_ranges = strict.sense().ranges_m
    assert strict_ranges[0] == plain[0]
    assert (strict_ranges[1:4] == p3at.sonar_max_range_m).all()
