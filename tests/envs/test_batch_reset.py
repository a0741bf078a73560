"""What a reset and the stall timer leave behind, checked against independent references: a reset
after an episode against a fresh env's reset, the Loyd power scale against the power law of a
sheared flow at the reference eight's centre height worked out from the limits, and the stall
timer against the rule that only one unbroken stall ends an episode."""

import math

import numpy as np
import pytest

from kite_env import TidalKiteEnv
from kite_env.envs.layout import E_STALL_SPEED_RATIO, KS_STALL_TIME

LIMITS = {"surface_m": 6.0, "seabed_m": 8.0, "margin_m": 10.0, "twist_turns": 2.0}
FLOW = {"speed_m_s": 1.6, "direction_deg": 70.0, "water_depth_m": 110.0, "turbulence_intensity": 0.0,
        "turbulence_time_s": 10.0, "shear_exponent": 0.0, "seed": 1}


def _reset(env, flow=FLOW, seed=0):
    return env.reset(seed=seed, options={"flow": flow, "start_depth_m": 55.0})


def test_a_reset_after_an_episode_gives_what_a_fresh_env_gives():
    """Nothing of an episode (reward terms, power, tension, the rudder) survives into the next: a
    reset after 40 steps of rudder commands alternating between the stops equals, key by key, a
    fresh env's reset with the same seed."""
    used, fresh = TidalKiteEnv(limits=LIMITS), TidalKiteEnv(limits=LIMITS)
    _reset(used)
    for k in range(40):
        _, _, terminated, truncated, info = used.step(np.array([1.0 if k % 2 else -1.0], dtype=np.float32))
        assert not (terminated or truncated)
    assert info["reward_rudder_rate"] < 0.0 and info["reward_power"] > 0.0   # the episode left terms behind
    obs_used, info_used = _reset(used)
    obs_fresh, info_fresh = _reset(fresh)
    np.testing.assert_array_equal(obs_used, obs_fresh)
    assert info_used.keys() == info_fresh.keys()
    for key, value in info_fresh.items():
        assert info_used[key] == value, key
    assert all(info_used[k] == 0.0 for k in info_used if k.startswith("reward_"))


def test_loyd_scale_takes_the_sheared_flow_at_the_eights_centre_height():
    """With a power-law shear ``U(h) = U_s (h / D)^a`` (reference height the surface) Loyd's limit
    scales as ``U^3``, so the sheared episode's power reference over the uniform one's is ``(h_c /
    D)^(3 a)``, ``h_c = R sin(phi_c)`` the height of the eight's centre above the anchor. Placement
    "centre" puts ``phi_c`` midway between the elevations of the limits' band (seabed limit plus
    margin, surface limit plus margin), worked out here from the limits alone."""
    a = 1.0 / 7.0
    env = TidalKiteEnv(limits=LIMITS, reward={"scale": "loyd"}, path={"placement": "centre"})
    _, uniform = _reset(env)
    _, sheared = _reset(env, {**FLOW, "shear_exponent": a})
    radius, depth = env.design.sphere_radius_m, FLOW["water_depth_m"]
    h_lo = LIMITS["seabed_m"] + LIMITS["margin_m"]
    h_hi = depth - LIMITS["surface_m"] - LIMITS["margin_m"]
    phi_c = 0.5 * (math.asin(h_lo / radius) + math.asin(h_hi / radius))
    h_c = radius * math.sin(phi_c)
    assert math.cos(phi_c) > 1.4 * math.sin(phi_c)     # cos instead of sin: 1.2x the ratio
    assert sheared["power_reference_w"] / uniform["power_reference_w"] == pytest.approx((h_c / depth) ** (3 * a),
                                                                                       rel=1e-9)


def _steps(env, n: int, stalled: bool) -> tuple[bool, dict]:
    """``n`` steps with the stall's speed criterion forced on (ratio 100: every kite is slower than
    100 x the flow) or off (ratio 0: none is); the stall angle is 180 deg, so only it counts."""
    env.batch.ep[E_STALL_SPEED_RATIO] = 100.0 if stalled else 0.0
    for _ in range(n):
        _, _, terminated, _, info = env.step(np.array([0.0], dtype=np.float32))
        if terminated:
            return True, info
    return False, info


def test_only_an_unbroken_stall_of_stall_time_ends_the_episode():
    """Two stalls of 0.8 x ``stall.time_s`` with one unstalled step between them do not end the
    episode (the timer restarts at 0 once unstalled); one stall of ``stall.time_s`` does, at its
    ``time_s / dt``-th step."""
    stall_s, dt = 2.0, 0.125          # dt a power of two: the timer sums it exactly
    env = TidalKiteEnv(limits=LIMITS, control_period_s=dt, stall={"alpha_deg": 180.0, "time_s": stall_s})
    _reset(env)
    short = round(0.8 * stall_s / dt)
    for stalled, n in ((True, short), (False, 1), (True, short)):
        ended, _ = _steps(env, n, stalled)
        assert not ended
        want = short * dt if stalled else 0.0
        assert env.batch.kites[0, KS_STALL_TIME] == pytest.approx(want, abs=1e-9)
    _reset(env)
    assert env.batch.kites[0, KS_STALL_TIME] == 0.0
    whole = round(stall_s / dt)
    assert not _steps(env, whole - 1, True)[0]
    ended, info = _steps(env, 1, True)
    assert ended and info["termination_reason"] == "stall"


@pytest.mark.parametrize("start_depth_m", [None, [20.0, 40.0]])
def test_a_scenario_takes_its_draws_one_uniform_each_in_the_documented_order(start_depth_m):
    """The scenario's draws against one scalar call each on a same-seeded generator, in the order
    the config lists them (the flow's ranges, the height fraction in [0.35, 0.55], the start depth
    if drawn, the turbulence's seed): the same flow, start depth and generator state after."""
    from kite_env.envs.batch import KiteBatch
    from kite_env.envs.config import FLOW_RANGES

    batch = KiteBatch(1, {"start_depth_m": start_depth_m, "flow": {"turbulence_intensity": [0.0, 0.2]}})
    for seed in range(5):
        rng, reference = np.random.default_rng(seed), np.random.default_rng(seed)
        scenario = batch.draw_scenario(rng)
        flow_draws = {name: reference.uniform(*batch.flow_ranges[key]) for key, (name, _, _) in FLOW_RANGES.items()}
        height_fraction = reference.uniform(0.35, 0.55)
        depth = reference.uniform(*start_depth_m) if start_depth_m else \
            flow_draws["water_depth_m"] - height_fraction * batch.radius_m
        flow_seed = int(reference.integers(0, 2**31 - 1))
        flow = scenario["flow"]
        assert {name: getattr(flow, name) for name in flow_draws} == flow_draws
        assert flow.seed == flow_seed and scenario["depth"] == depth
        assert rng.bit_generator.state == reference.bit_generator.state
