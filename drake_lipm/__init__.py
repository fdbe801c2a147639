"""drake-lipm: 3D Linear Inverted Pendulum Mode walking for bipeds simulated in Drake.

``drake_lipm`` holds the planning side: LIPM mathematics (:mod:`drake_lipm.lipm.dynamics`), Meltran V's
lateral stepping (:mod:`drake_lipm.lipm.lateral`), the foot-placement law (:mod:`drake_lipm.lipm.placement`),
footstep sequences with direction control (:mod:`drake_lipm.lipm.footsteps`), robot descriptions
(:mod:`drake_lipm.robot.description`) and the configuration tree (:mod:`drake_lipm.config`).
"""

from drake_lipm.errors import (
    ConfigError,
    DrakeLipmError,
    DrakeLipmFailure,
    FootstepPlanError,
    RobotModelError,
    UnknownRobotError,
    UnknownScenarioError,
)

__all__ = [
    "ConfigError",
    "DrakeLipmError",
    "DrakeLipmFailure",
    "FootstepPlanError",
    "RobotModelError",
    "UnknownRobotError",
    "UnknownScenarioError",
]
__version__ = "0.1.0"
