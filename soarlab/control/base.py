"""The controller seam: every controller, learning or not, is driven the same way by the loop.

The loop calls ``reset`` once with the initial state, then ``act`` once per control period with the
newest state. A learning controller computes its own reward from consecutive states (so that it sees
only what it could measure on board) and updates inside ``act``. ``pause`` tells a controller that
somebody else (the arena guard) is flying: it must neither act nor learn across the gap.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from soarlab.aircraft.base import AircraftState, Command

if TYPE_CHECKING:
    from soarlab.control.alpha import AlphaPolicy


class NoTheta:
    """For a controller that learns nothing: no parameters to log or save."""

    theta: np.ndarray | None = None

    def save_theta(self, path: str | Path) -> None:
        from soarlab.errors import ParameterError

        raise ParameterError(f"{type(self).__name__}: has no theta to save")

    def load_theta(self, path: str | Path) -> None:
        from soarlab.errors import ParameterError

        raise ParameterError(f"controller.warm_start: {type(self).__name__} learns no theta to start from")


@runtime_checkable
class Controller(Protocol):
    """Besides the four calls, what the loop uses: ``theta``, a learner's parameters as an array (a
    copy; None for a controller that learns none), logged, saved with ``save_theta`` at the end of a
    run and loaded with ``load_theta`` for a warm start, and ``alpha_policy``, how it sets alpha (the
    arena guard holds alpha the same way)."""

    theta: np.ndarray | None
    alpha_policy: AlphaPolicy

    def reset(self, state: AircraftState) -> Command: ...

    def act(self, state: AircraftState) -> Command: ...

    def pause(self) -> None: ...

    def log_fields(self) -> dict[str, float]:
        """Scalars worth logging at this step (names carry units), e.g. the reward or a guard flag."""
        ...

    def save_theta(self, path: str | Path) -> None:
        """Write ``theta`` where a later run can warm-start from it (never called when it is None)."""
        ...

    def load_theta(self, path: str | Path) -> None:
        """Start from a theta ``save_theta`` wrote (``controller.warm_start``)."""
        ...
