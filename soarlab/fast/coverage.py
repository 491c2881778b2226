"""Which scenarios the fast engine flies: a question answered without loading numba (``soarlab run``
asks it of every flight to offer ``--engine fast``)."""

from __future__ import annotations

from soarlab.scenario.schema import Scenario

FLOWN_CONTROLLERS = (
    "qlearning", "straight", "fixed_bank", "climb_rule", "qlambda", "cue_sarsa", "ekf_thermal", "oracle",
)  # fmt: skip
"""The controllers with kernels (``soarlab.fast.layout.CONTROLLERS``, which a test holds equal)."""


def unsupported_reason(scenario: Scenario) -> str | None:
    """Why the fast engine cannot fly ``scenario`` (None if it can): it covers the point mass and the
    JSBSim backend (``jsbsim_loop``) flown by the Q-learner or a baseline under the arena guard;
    everything else flies through ``soarlab.sim``."""
    if scenario.backend not in ("pointmass", "jsbsim"):
        return f"backend {scenario.backend!r} (the fast engine flies the point mass and jsbsim only)"
    if scenario.controller.type not in FLOWN_CONTROLLERS:
        return (
            f"controller {scenario.controller.type!r} (the fast engine flies {', '.join(FLOWN_CONTROLLERS)})"
        )
    if scenario.controller.type == "cue_sarsa":
        params = scenario.controller.params or {}
        if any(float(params.get(key, 0.0)) > 0.0 for key in ("az_noise_mps2", "dw_noise_mps")):
            return "cue_sarsa with sensor noise (the fast engine flies its noise-free cues only)"
    return None
