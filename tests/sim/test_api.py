"""The simulator's public names and signatures, which the navigator and the CLI rely on."""

from __future__ import annotations

import dataclasses
import inspect

import core.sim
from core.sim import SimConfig, SimSnapshot, Simulator, SonarNoise, SonarScan


def test_public_names_are_pinned() -> None:
    assert sorted(core.sim.__all__) == [
        "ClearanceProbe",
        "PhysicsTuning",
        "SimConfig",
        "SimSnapshot",
        "Simulator",
        "SonarNoise",
        "SonarScan",
        "footprint_clearance",
        "parse_noise",
    ]


def test_value_types_have_the_agreed_fields() -> None:
    def names(cls: type) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    assert names(SonarNoise) == ["kind", "sigma", "dropout_prob", "specular_max_incidence_rad"]
    assert names(SimConfig) == [
        "physics_dt_s",
        "rays_per_beam",
        "noise",
        "firing_order",
        "firing_period_s",
        "seed",
        "sensors",
    ]
    assert names(SonarScan) == ["time_s", "ranges_m", "fresh"]
    assert names(SimSnapshot) == [
        "time_s",
        "pose",
        "speed_mps",
        "turn_rate_radps",
        "steering_rad",
        "footprint",
        "sonar_origins",
        "sonar_ranges_m",
        "sonar_headings_rad",
        "collisions",
        "in_contact",
        "laser",
    ]
    assert SimConfig() == SimConfig(0.02, 3, SonarNoise(), False, 0.04, 0)


def test_simulator_methods_and_properties() -> None:
    params = list(inspect.signature(Simulator.__init__).parameters)
    assert params[:5] == ["self", "world_map", "robot", "start", "config"]
    assert list(inspect.signature(Simulator.step).parameters) == ["self", "command", "duration_s"]
    for name in ("sense", "set_map", "reset", "snapshot"):
        assert callable(getattr(Simulator, name))
    for name in (
        "pose",
        "time_s",
        "collisions",
        "in_contact",
        "speed_mps",
        "turn_rate_radps",
        "steering_rad",
    ):
        assert isinstance(inspect.getattr_static(Simulator, name), property)
