"""Controllers by name, for the CLI, the benchmarks and the server."""

from __future__ import annotations

from collections.abc import Callable

from core.nav.base import Navigator
from core.nav.bbfh import BBFHNavigator
from core.nav.crbc import CRBCNavigator
from core.nav.vff import VFFNavigator
from core.nav.vfh import VFHNavigator
from core.nav.vfhplus import VFHPlusNavigator
from core.robots import RobotSpec

_FACTORIES: dict[str, Callable[[RobotSpec], Navigator]] = {
    "bbfh": BBFHNavigator,
    "crbc": CRBCNavigator,
    "vff": VFFNavigator,
    "vfh": VFHNavigator,
    "vfhplus": VFHPlusNavigator,
}


def controller_names() -> list[str]:
    return sorted(_FACTORIES)


def make_navigator(name: str, robot: RobotSpec) -> Navigator:
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise ValueError(
            f"unknown controller {name!r}: choose one of {', '.join(controller_names())}"
        ) from None
    return factory(robot)
