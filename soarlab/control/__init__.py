"""Controllers on one seam (``base.Controller``): the paper's Q-learner, baselines and the arena guard
(MODELS.md §4, paper section 5), found by name in ``registry``."""

from __future__ import annotations

from soarlab.control.alpha import AirRelativeAlpha, AlphaPolicy, ConstantAlpha, GammadotDamping
from soarlab.control.arena import ArenaGuard
from soarlab.control.base import Controller
from soarlab.control.baselines import ClimbRule, ClimbRuleConfig, FixedBank, FixedBankConfig, Straight
from soarlab.control.features import READINGS, ObservationScales, quadratic_features, squash
from soarlab.control.q_learning import QLearningConfig, QLearningController, load_theta, save_theta
from soarlab.control.registry import (
    build_alpha_policy,
    build_controller,
    controller_names,
)

__all__ = [
    "READINGS",
    "AirRelativeAlpha",
    "AlphaPolicy",
    "ArenaGuard",
    "ClimbRule",
    "ClimbRuleConfig",
    "ConstantAlpha",
    "Controller",
    "FixedBank",
    "FixedBankConfig",
    "GammadotDamping",
    "ObservationScales",
    "QLearningConfig",
    "QLearningController",
    "Straight",
    "build_alpha_policy",
    "build_controller",
    "controller_names",
    "load_theta",
    "quadratic_features",
    "save_theta",
    "squash",
]
