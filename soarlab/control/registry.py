"""Controllers found by name, built from keyword parameters (like ``soarlab.aircraft.registry``).

``params`` holds the controller's own parameters: ``QLearningConfig``'s fields for ``qlearning``,
``FixedBankConfig``'s for ``fixed_bank``, ``ClimbRuleConfig``'s for ``climb_rule``, none for
``straight``. An unknown parameter is a ParameterError naming it.

The angle of attack is not a controller parameter but an alpha policy (``soarlab.control.alpha``),
given by keywords: ``alpha_mode`` ``"constant"`` (default), ``"damped"`` (``GammadotDamping``) or
``"air_relative"`` (``AirRelativeAlpha``),
``alpha_rad`` (default: the airframe's best-glide alpha), ``alpha_damping_gain_s`` (default 0.2 s) and
``alpha_authority_rad`` (default 3 deg), or a ready ``alpha_policy`` object.

``cue_sarsa`` takes ``CueSarsaConfig``'s fields (span and best-glide baseline from the airframe unless
given) and samples its wing-tip cue in the wind field bound by ``bind_air`` (``soarlab.control.cue_sarsa``).
``ekf_thermal`` (``EkfThermalConfig``'s fields) and ``oracle`` (``OracleConfig``'s) need the airframe
(their polar); ``oracle`` also reads the thermal field, given as ``field`` (or bound later with
``Oracle.bind_field``).

``ppo_policy`` (``PolicyConfig``'s fields: ``model_path`` of a stable-baselines3 PPO ``.zip``) flies a
trained policy on the cue environment's observation (``soarlab.control.ppo_policy``; the optional ``rl``
extra); it samples the wing-tip cue in ``field``.

``qlearning`` needs ``rng``, its exploration Generator (``seeding.generator(seed, "exploration")``);
a warm start is ``controller.load_theta(path)``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np

from soarlab.aircraft.base import missing_members
from soarlab.control.alpha import AirRelativeAlpha, AlphaPolicy, ConstantAlpha, GammadotDamping
from soarlab.control.base import Controller
from soarlab.control.baselines import ClimbRule, ClimbRuleConfig, FixedBank, FixedBankConfig, Straight
from soarlab.control.q_learning import QLearningConfig, QLearningController
from soarlab.errors import ParameterError, check_finite, check_positive
from soarlab.units import RAD_PER_DEG

ALPHA_MODES = ("constant", "damped", "air_relative", "air_relative_damped")
DEFAULT_DAMPING_GAIN_S = 0.2
DEFAULT_ALPHA_AUTHORITY_RAD = 3.0 * RAD_PER_DEG


class HasBestGlideAlpha(Protocol):
    """What the registry needs of an airframe (``BeelerAirframe`` has it)."""

    def best_glide_alpha_rad(self) -> float: ...


def controller_names() -> list[str]:
    return sorted(CONTROLLERS)


def build_controller(
    name: str,
    params: Mapping[str, Any] | None = None,
    *,
    airframe: HasBestGlideAlpha | None,
    rng: np.random.Generator | None = None,
    control_dt_s: float,
    alpha_mode: str = "constant",
    alpha_rad: float | None = None,
    alpha_damping_gain_s: float | None = None,
    alpha_authority_rad: float | None = None,
    alpha_policy: AlphaPolicy | None = None,
    field: Any = None,
    sensor_rng: np.random.Generator | None = None,
) -> Controller:
    """Build the named controller with its alpha policy (see the module docstring)."""
    try:
        factory = CONTROLLERS[name]
    except (KeyError, TypeError):
        raise ParameterError(
            f"controller: unknown controller {name!r}; expected one of {controller_names()}"
        ) from None
    try:
        check_positive("control_dt_s", control_dt_s)
        if alpha_policy is None:
            alpha_policy = build_alpha_policy(
                alpha_mode,
                airframe=airframe,
                alpha_rad=alpha_rad,
                damping_gain_s=alpha_damping_gain_s,
                authority_rad=alpha_authority_rad,
            )
        extra = _EXTRA_INPUTS.get(name, lambda **_: {})(airframe=airframe, field=field, sensor_rng=sensor_rng)
        controller = factory(
            dict(params or {}), alpha_policy=alpha_policy, rng=rng, control_dt_s=control_dt_s, **extra
        )
    except ParameterError as error:
        raise ParameterError(f"controller {name!r}: {error}") from None
    missing = missing_members(controller, Controller)
    if missing:
        raise ParameterError(
            f"controller {name!r}: {type(controller).__name__} lacks {', '.join(missing)} of the "
            "Controller interface (soarlab.control.base; a controller that learns nothing can inherit "
            "NoTheta)"
        )
    return controller


def build_alpha_policy(
    mode: str = "constant",
    *,
    airframe: HasBestGlideAlpha | None,
    alpha_rad: float | None = None,
    damping_gain_s: float | None = None,
    authority_rad: float | None = None,
) -> AlphaPolicy:
    """``ConstantAlpha``, ``GammadotDamping`` or ``AirRelativeAlpha`` about ``alpha_rad`` (default the
    airframe's best glide)."""
    if mode not in ALPHA_MODES:
        raise ParameterError(f"alpha_mode: expected one of {list(ALPHA_MODES)}, got {mode!r}")
    if alpha_rad is not None:
        alpha_0_rad = check_finite("alpha_rad", alpha_rad)
    elif airframe is not None:
        alpha_0_rad = airframe.best_glide_alpha_rad()
    else:
        raise ParameterError("alpha_rad: required when no airframe is given (airframe is None)")
    if mode in ("constant", "air_relative"):
        for key, value in (("alpha_damping_gain_s", damping_gain_s), ("alpha_authority_rad", authority_rad)):
            if value is not None and value != 0.0:
                raise ParameterError(f"{key}: only for the damped alpha modes, got {value!r}")
        return ConstantAlpha(alpha_0_rad) if mode == "constant" else AirRelativeAlpha(alpha_0_rad)
    gains = {
        "k_q_s": DEFAULT_DAMPING_GAIN_S if damping_gain_s is None else damping_gain_s,
        "authority_rad": DEFAULT_ALPHA_AUTHORITY_RAD if authority_rad is None else authority_rad,
    }
    if mode == "damped":
        return GammadotDamping(alpha_0_rad, **gains)
    return AirRelativeAlpha(alpha_0_rad, **gains)


def _build_qlearning(params: dict[str, Any], *, alpha_policy, rng, control_dt_s) -> Controller:
    config = _config(QLearningConfig, params)
    if not isinstance(rng, np.random.Generator):
        raise ParameterError(
            f"rng: qlearning needs a numpy Generator (seeding.generator(seed, 'exploration')), got {rng!r}"
        )
    return QLearningController(config, alpha_policy=alpha_policy, rng=rng)


def _build_qlambda(params: dict[str, Any], *, alpha_policy, rng, control_dt_s) -> Controller:
    from soarlab.control.q_lambda import QLambdaConfig, QLambdaController

    params = dict(params)
    trace_decay = params.pop("trace_decay", QLambdaConfig.__dataclass_fields__["trace_decay"].default)
    config = QLambdaConfig(_config(QLearningConfig, params), trace_decay=trace_decay)
    if not isinstance(rng, np.random.Generator):
        raise ParameterError(
            f"rng: qlambda needs a numpy Generator (seeding.generator(seed, 'exploration')), got {rng!r}"
        )
    return QLambdaController(config, alpha_policy=alpha_policy, rng=rng)


def _build_straight(params: dict[str, Any], *, alpha_policy, rng, control_dt_s) -> Controller:
    _reject_unknown(params, ())
    return Straight(alpha_policy=alpha_policy)


def _build_fixed_bank(params: dict[str, Any], *, alpha_policy, rng, control_dt_s) -> Controller:
    return FixedBank(_config(FixedBankConfig, params), alpha_policy=alpha_policy)


def _build_climb_rule(params: dict[str, Any], *, alpha_policy, rng, control_dt_s) -> Controller:
    return ClimbRule(_config(ClimbRuleConfig, params), alpha_policy=alpha_policy, control_dt_s=control_dt_s)


# -- the cue learner (soarlab.control.cue_sarsa) ---------------------------------------------------------


def _build_cue_sarsa(
    params: dict[str, Any], *, alpha_policy, rng, control_dt_s, airframe, field, sensor_rng
) -> Controller:
    from soarlab.control.cue_sarsa import CueSarsaConfig, CueSarsaController, config_with_airframe

    _reject_unknown(params, tuple(field.name for field in dataclasses.fields(CueSarsaConfig)))
    if not isinstance(rng, np.random.Generator):
        raise ParameterError(
            f"rng: cue_sarsa needs a numpy Generator (seeding.generator(seed, 'exploration')), got {rng!r}"
        )
    config = config_with_airframe(params, airframe)
    controller = CueSarsaController(config, alpha_policy=alpha_policy, rng=rng, control_dt_s=control_dt_s)
    if field is not None:
        controller.bind_air(field, sensor_rng)
    return controller


# -- end of the cue learner ---------------------------------------------------------------------------------

CONTROLLERS: dict[str, Callable[..., Controller]] = {
    "qlearning": _build_qlearning,
    "qlambda": _build_qlambda,
    "straight": _build_straight,
    "fixed_bank": _build_fixed_bank,
    "climb_rule": _build_climb_rule,
    "cue_sarsa": _build_cue_sarsa,
}


# --- the thermalling baselines: ekf_thermal (causal) and oracle (reads the field: an upper bound) ----


def _build_ekf_thermal(params: dict[str, Any], *, alpha_policy, rng, control_dt_s, airframe) -> Controller:
    from soarlab.control.ekf_thermal import EkfThermal, EkfThermalConfig

    config = _config(EkfThermalConfig, params)
    return EkfThermal(config, alpha_policy=alpha_policy, control_dt_s=control_dt_s, airframe=airframe)


def _build_oracle(params: dict[str, Any], *, alpha_policy, rng, control_dt_s, airframe, field) -> Controller:
    from soarlab.control.oracle import Oracle, OracleConfig

    config = _config(OracleConfig, params)
    return Oracle(
        config, alpha_policy=alpha_policy, control_dt_s=control_dt_s, airframe=airframe, field=field
    )


def _build_ppo_policy(
    params: dict[str, Any], *, alpha_policy, rng, control_dt_s, airframe, field
) -> Controller:
    from soarlab.control import ppo_policy

    _reject_unknown(params, tuple(f.name for f in dataclasses.fields(ppo_policy.PolicyConfig)))
    return ppo_policy.build(
        params, alpha_policy=alpha_policy, control_dt_s=control_dt_s, airframe=airframe, field=field
    )


CONTROLLERS["ekf_thermal"] = _build_ekf_thermal
CONTROLLERS["oracle"] = _build_oracle
CONTROLLERS["ppo_policy"] = _build_ppo_policy
_EXTRA_INPUTS: dict[str, Callable[..., dict[str, Any]]] = {
    "ekf_thermal": lambda *, airframe, field, sensor_rng: {"airframe": airframe},
    "oracle": lambda *, airframe, field, sensor_rng: {"airframe": airframe, "field": field},
    "ppo_policy": lambda *, airframe, field, sensor_rng: {"airframe": airframe, "field": field},
    "cue_sarsa": lambda *, airframe, field, sensor_rng: {
        "airframe": airframe,
        "field": field,
        "sensor_rng": sensor_rng,
    },
}
"""What a controller needs besides the common inputs: the airframe (its polar: ekf_thermal, the oracle,
the cue learner's span and best-glide sink), the wind field (the oracle reads it; the cue learner
senses it at its wing tips) and the sensors' noise stream (the cue learner's)."""


def _config(cls: type, params: Mapping[str, Any]) -> Any:
    _reject_unknown(params, tuple(field.name for field in dataclasses.fields(cls)))
    return cls(**params)


def _reject_unknown(params: Mapping[str, Any], known: tuple[str, ...]) -> None:
    for key in params:
        if key not in known:
            expected = f"expected one of {sorted(known)}" if known else "this controller takes none"
            raise ParameterError(f"unknown parameter {key!r}; {expected}")
