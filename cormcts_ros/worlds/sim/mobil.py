"""MOBIL lane-change decision ("Minimizing Overall Braking Induced by Lane changes").

For a vehicle c considering a change, with n the new follower in the target lane and o
the old follower in the current lane, and accelerations a (now) and a~ (after the change):

    safety:    a~_n >= -b_safe                         (nobody is forced to brake hard)
    incentive: a~_c - a_c + p (a~_n - a_n + a~_o - a_o) +- a_bias > a_thr

``a_bias`` is added for changes to the right and subtracted for changes to the left
(keep-right rule). A *mandatory* change (the vehicle's lane ends) needs only the safety
criterion. These are pure functions of numbers; the world gathers the accelerations.
"""

from __future__ import annotations

from dataclasses import dataclass

from cormcts_ros.worlds.sim.config import MobilParams


@dataclass(frozen=True)
class MobilInputs:
    """The accelerations [m/s^2] MOBIL weighs for one candidate change (0 when a role is empty)."""

    own_now: float  # a_c
    own_after: float  # a~_c
    new_follower_now: float = 0.0  # a_n
    new_follower_after: float = 0.0  # a~_n
    old_follower_now: float = 0.0  # a_o
    old_follower_after: float = 0.0  # a~_o


def mobil_safe(inputs: MobilInputs, params: MobilParams) -> bool:
    """Safety criterion: the new follower needs to brake at most ``safe_decel_mps2``."""
    return inputs.new_follower_after >= -params.safe_decel_mps2


def mobil_incentive_mps2(inputs: MobilInputs, to_right: bool, params: MobilParams) -> float:
    """Left-hand side of the incentive criterion, keep-right bias included [m/s^2]."""
    own = inputs.own_after - inputs.own_now
    others = (
        inputs.new_follower_after
        - inputs.new_follower_now
        + inputs.old_follower_after
        - inputs.old_follower_now
    )
    bias = params.keep_right_bias_mps2 if to_right else -params.keep_right_bias_mps2
    return own + params.politeness * others + bias


def mobil_accepts(
    inputs: MobilInputs, to_right: bool, mandatory: bool, params: MobilParams
) -> bool:
    """Whether the change is made: safe, and (unless mandatory) worth it."""
    if not mobil_safe(inputs, params):
        return False
    return mandatory or mobil_incentive_mps2(inputs, to_right, params) > params.threshold_mps2
