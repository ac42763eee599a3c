"""Controllers by name, for the CLI, the benchmarks and the server.

Light to import: each controller's module (numba kernels and all) loads when one is made,
so the command line can list the names in its help without paying for the algorithms.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from core.nav.base import Navigator
    from core.robots import RobotSpec

#: The behaviour networks of BBFH (and CRBC), in the order ``bbfh.json`` lists them; the
#: arbiter is not one. Here, not in :mod:`core.nav.behaviours`, so the command line can
#: list them without loading the networks' code.
BEHAVIOUR_NETWORKS = (
    "goal_seeking",
    "goal_seeking_fr",
    "obstacle_avoidance",
    "wall_following_left",
    "wall_following_right",
)
#: Every network a navigator with behaviours loads: the behaviours and the arbiter.
NETWORK_NAMES = (*BEHAVIOUR_NETWORKS, "arbiter")


def _bbfh(robot: RobotSpec) -> Navigator:
    from core.nav.bbfh import BBFHNavigator

    return BBFHNavigator(robot)


def _crbc(robot: RobotSpec) -> Navigator:
    from core.nav.crbc import CRBCNavigator

    return CRBCNavigator(robot)


def _vff(robot: RobotSpec) -> Navigator:
    from core.nav.vff import VFFNavigator

    return VFFNavigator(robot)


def _vfh(robot: RobotSpec) -> Navigator:
    from core.nav.vfh import VFHNavigator

    return VFHNavigator(robot)


def _vfhplus(robot: RobotSpec) -> Navigator:
    from core.nav.vfhplus import VFHPlusNavigator

    return VFHPlusNavigator(robot)


_FACTORIES: dict[str, Callable[[RobotSpec], Navigator]] = {
    "bbfh": _bbfh,
    "crbc": _crbc,
    "vff": _vff,
    "vfh": _vfh,
    "vfhplus": _vfhplus,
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
