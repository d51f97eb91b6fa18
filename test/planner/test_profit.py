"""COR-MP resources on hand-computed cases (docs/profit_model.md)."""

import math

import pytest

from cormcts_ros.planner.config import ProfitConfig, ResourceReferences, ResourceWeights
from cormcts_ros.planner.profit import (
    ResourceLevels,
    apriori_lane_level,
    comfort_level,
    energy_level,
    lane_change_distance_m,
    leader_sustained_speed_mps,
    loss_averse_utility,
    objective_level,
    pass_or_yield_distance_m,
    profit_value,
    required_gap_m,
    safety_level,
    specific_traction_power_w_per_kg,
    speed_level,
    sustainable_speed_mps,
    weighted_utilities,
)

CFG = ProfitConfig()


def test_loss_averse_utility_is_identity_above_reference_and_steeper_below():
    assert loss_averse_utility(0.9, 0.8, 2.25) == pytest.approx(0.9)
    assert loss_averse_utility(0.5, 0.8, 2.25) == pytest.approx(0.8 - 2.25 * 0.3)  # 0.125
    assert loss_averse_utility(0.0, 0.8, 2.25) == pytest.approx(
        -1.0
    )  # a lost resource drags v down
    # a loss of 0.1 below the reference costs 2.25x what a gain of 0.1 above it brings
    gain = loss_averse_utility(0.9, 0.8, 2.25) - 0.8
    loss = 0.8 - loss_averse_utility(0.7, 0.8, 2.25)
    assert loss == pytest.approx(2.25 * gain)


def test_profit_value_full_resources_is_one_and_hand_case():
    assert profit_value(ResourceLevels(1, 1, 1, 1, 1, 1), CFG) == pytest.approx(1.0)
    levels = ResourceLevels(
        safety=1.0, speed=0.4, objective=1.0, comfort=1.0, apriori_lane=1.0, energy=0.9
    )
    w = CFG.weights
    expected = (
        w.safety * 1.0
        + w.speed * (0.8 - 2.25 * 0.4)
        + w.objective * 1.0
        + w.comfort * 1.0
        + w.apriori_lane * 1.0
        + w.energy * 0.9
    )
    assert profit_value(levels, CFG) == pytest.approx(expected)
    assert sum(weighted_utilities(levels, CFG).values()) == pytest.approx(expected)


def test_profit_value_is_clipped_to_unit_interval():
    assert profit_value(ResourceLevels(0, 0, 0, 0, 0, 0), CFG) == 0.0


def test_safety_level():
    assert required_gap_m(10.0, 1.0, 2.0) == pytest.approx(12.0)
    assert safety_level(math.inf) == 1.0
    assert safety_level(0.5) == pytest.approx(0.5)
    assert safety_level(-1.0) == 0.0
    assert safety_level(math.nan) == 0.0


def test_speed_level_progress_capped_by_leader_and_overspeed():
    assert speed_level(8.0, math.inf, 13.9, 0.05) == pytest.approx(8.0 / 13.9)
    assert sustainable_speed_mps(10.0, 5.0) == 5.0
    assert sustainable_speed_mps(10.0, math.inf) == 10.0
    assert speed_level(8.0, 5.0, 10.0, 0.05) == pytest.approx(0.5)  # closing in on a 5 m/s leader
    assert speed_level(15.0, math.inf, 10.0, 0.05) == pytest.approx(1.0 - (1.5 - 1.05))
    assert speed_level(0.0, math.inf, 10.0, 0.05) == 0.0


def test_leader_sustained_speed_counts_the_free_gap_over_the_closing_time():
    # a standing queue 140 m ahead leaves 14 m/s for 10 s of driving up to it
    assert leader_sustained_speed_mps(0.0, 140.0, 10.0) == pytest.approx(14.0)
    assert leader_sustained_speed_mps(5.0, 20.0, 10.0) == pytest.approx(7.0)
    # at or inside the needed gap, and with the closing time off: the leader's own speed
    assert leader_sustained_speed_mps(5.0, -3.0, 10.0) == 5.0
    assert leader_sustained_speed_mps(5.0, 140.0, 0.0) == 5.0
    assert leader_sustained_speed_mps(-1.0, 0.0, 10.0) == 0.0


def test_comfort_level():
    assert comfort_level(0.0, 0.0, CFG) == 1.0
    assert comfort_level(3.0, 0.0, CFG) == 0.0
    assert comfort_level(1.5, 2.0, CFG) == pytest.approx(1.0 - math.hypot(0.5, 0.5))


def test_objective_level_and_lane_change_distance():
    assert lane_change_distance_m(
        1, 10.0, 3.0, CFG.objective_min_speed_mps, CFG.objective_buffer_m
    ) == pytest.approx(10.0 * 3.0 + 10.0)
    assert lane_change_distance_m(
        -2, 1.0, 3.0, CFG.objective_min_speed_mps, CFG.objective_buffer_m
    ) == pytest.approx(2 * (3.0 * 3.0 + 10.0))  # speed floor 3
    assert objective_level(100.0, 40.0, 20.0) == 1.0
    assert objective_level(50.0, 40.0, 20.0) == pytest.approx(0.5)
    assert objective_level(30.0, 40.0, 20.0) == 0.0
    assert objective_level(-5.0, 0.0, 20.0) == 1.0  # nothing owed


def test_pass_or_yield_distance():
    # pass: 10 m/s vs 5 m/s, 20 m to gain -> 4 s -> 40 m; yield: the ego must stop first -> 33.3 m
    assert pass_or_yield_distance_m(20.0, 5.0, 10.0, 5.0, 1.5) == pytest.approx(
        0.5 * 10.0 * 10.0 / 1.5
    )
    # yield without stopping: dv = 0, 1.5 m/s^2, 3 m -> t = 2 s -> 10*2 - 0.5*1.5*4 = 17 m
    assert pass_or_yield_distance_m(30.0, 3.0, 10.0, 10.0, 1.5) == pytest.approx(17.0)
    assert pass_or_yield_distance_m(20.0, -1.0, 10.0, 5.0, 1.5) == 0.0  # already clear behind


def test_apriori_lane_level():
    assert apriori_lane_level(0, 0, 2) == 1.0
    assert apriori_lane_level(1, 0, 2) == 0.0
    assert apriori_lane_level(1, 0, 3) == pytest.approx(0.5)


def test_energy_level():
    rolling, aero = CFG.energy_roll_coeff * 9.81, CFG.energy_aero_per_mass
    power = specific_traction_power_w_per_kg(10.0, 0.0, rolling, aero)
    assert power == pytest.approx(10.0 * (0.012 * 9.81 + 2.6e-4 * 100.0))
    assert energy_level(power, CFG.energy_ref_power_w_per_kg) == pytest.approx(1.0 - power / 20.0)
    assert (
        specific_traction_power_w_per_kg(10.0, -3.0, rolling, aero) == 0.0
    )  # braking costs no traction energy
    assert energy_level(100.0, CFG.energy_ref_power_w_per_kg) == 0.0


def test_weights_must_sum_to_one():
    with pytest.raises(ValueError, match="sum to 1"):
        ResourceWeights(safety=0.5)
    with pytest.raises(ValueError, match="references.speed"):
        ResourceReferences(speed=1.5)
