from __future__ import annotations

import pytest

from server.settings import SettingsError, is_loopback, load_settings, parse_speed


def test_non_loopback_bind_without_token_is_refused() -> None:
    with pytest.raises(SettingsError, match="needs a token"):
        load_settings({"host": "0.0.0.0"}, {})


def test_non_loopback_bind_with_token_is_allowed() -> None:
    s = load_settings({"host": "0.0.0.0"}, {"NFNAV_TOKEN": "abc"})
    assert s.token == "abc" and not s.token_generated


def test_loopback_generates_a_token() -> None:
    a, b = load_settings({}, {}), load_settings({}, {})
    assert a.token_generated and len(a.token) >= 16 and a.token != b.token


def test_flags_win_over_environment() -> None:
    s = load_settings({"port": 9001}, {"NFNAV_PORT": "9002", "NFNAV_SPEED": "max"})
    assert s.port == 9001
    assert s.speed_factor is None and s.speed_label == "max"


@pytest.mark.parametrize(("text", "factor"), [("1", 1.0), ("4", 4.0), ("MAX", None)])
def test_parse_speed(text: str, factor: float | None) -> None:
    assert parse_speed(text) == factor


@pytest.mark.parametrize("text", ["0", "-2", "fast", "inf"])
def test_bad_speed_says_what_to_give(text: str) -> None:
    with pytest.raises(SettingsError, match="speed"):
        parse_speed(text)


def test_bad_port_and_backend() -> None:
    with pytest.raises(SettingsError, match="port"):
        load_settings({"port": 70000}, {})
    with pytest.raises(SettingsError, match="choose sim"):
        load_settings({"backend": "ros"}, {})
    with pytest.raises(SettingsError, match="needs the robot's port"):
        load_settings({"backend": "p3at"}, {})
    with pytest.raises(SettingsError, match="add --backend p3at"):
        load_settings({"robot_url": "socket://127.0.0.1:8101"}, {})
    with pytest.raises(SettingsError, match="three numbers"):
        load_settings({"backend": "p3at", "robot_url": "loop://", "hard_iron": "1,2"}, {})
    s = load_settings(
        {"backend": "p3at", "robot_url": "/dev/ttyUSB0", "hub_url": "/dev/ttyACM0"},
        {"NFNAV_HARD_IRON": "0.1,-1.5,1.1"},
    )
    assert (s.robot_url, s.hub_url) == ("/dev/ttyUSB0", "/dev/ttyACM0")
    assert s.hard_iron_ut == (0.1, -1.5, 1.1)


def test_loopback_detection() -> None:
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("192.168.1.4") and not is_loopback(None)
