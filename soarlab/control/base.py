"""The controller seam: every controller, learning or not, is driven the same way by the loop.

The loop calls ``reset`` once with the initial state, then ``act`` once per control period with the
newest state. A learning controller computes its own reward from consecutive states (so that it sees
only what it could measure on board) and updates inside ``act``. ``pause`` tells a controller that
somebody else (the arena guard) is flying: it must neither act nor learn across the gap.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from soarlab.aircraft.base import AircraftState, Command


@runtime_checkable
class Controller(Protocol):
    def reset(self, state: AircraftState) -> Command: ...

    def act(self, state: AircraftState) -> Command: ...

    def pause(self) -> None: ...

    def log_fields(self) -> dict[str, float]:
        """Scalars worth logging at this step (names carry units), e.g. the reward or a guard flag."""
        ...
