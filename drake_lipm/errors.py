"""The exception hierarchy of drake-lipm: two branches.

* Bad input derives from :class:`DrakeLipmError` (a configuration value, a robot, a scenario, a model file,
  a footstep plan): the CLI turns each into one line on stderr and exit status 2, and writes nothing.
* A run that cannot go on derives from :class:`DrakeLipmFailure` (a whole-body QP or an MPC without a
  solution): the run ends with status ``failed`` and that reason, exit status 1, and its files are written.
"""

from __future__ import annotations


class DrakeLipmError(Exception):
    """Base class of all errors raised by drake-lipm for bad input."""


class DrakeLipmFailure(Exception):
    """Base class of the runtime failures: the input was valid, but the run could not go on."""


class StateNotFinite(DrakeLipmFailure):
    """A plant state with a NaN or an infinity reached a model (the simulation diverged).

    Raised before Drake is handed the state: its ``SetPositions*`` stop the whole process on a non-finite value.
    """


class ConfigError(DrakeLipmError, ValueError):
    """A configuration key is unknown, or its value has the wrong type or is out of range."""

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.key = key


class UnknownRobotError(DrakeLipmError, KeyError):
    """No robot of that name exists in ``urdf/``."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self.args[0]


class UnknownScenarioError(DrakeLipmError, KeyError):
    """No scenario of that name exists."""

    def __str__(self) -> str:
        return self.args[0]


class RobotModelError(DrakeLipmError):
    """A robot model file does not parse, or its sidecar lacks a key or is inconsistent."""


class FootstepPlanError(DrakeLipmError):
    """A footstep plan cannot be made or executed with the given parameters."""


class DrakeLipmWarning(UserWarning):
    """Base of drake-lipm's warnings; the CLI prints each as one line ``warning: ...``."""


class DeprecatedKeyWarning(DrakeLipmWarning):
    """A configuration key that still works for one release, replaced by another."""


class FrictionDemandWarning(DrakeLipmWarning):
    """The plan asks for more horizontal force than friction gives (``summary.json`` ``plan_friction_demand`` > 1).

    A warning, not an error: the controller may still press harder for a moment and walk (measured up
    to about 1.05), and a user exploring the limits wants the run. The CLI prints it as one line.
    """
