"""The realistic sensors' compiled parts (``observation.sensors = "realistic"``, :doc:`/environment`):
the sensor noise and the estimates of the flow's direction and speed that replace the mean-flow
oracle.

The noise is counter-based: draw ``channel`` of step ``k`` is a pure function of the episode's
noise seed (drawn at the reset by the env's seeded generator), ``k`` and ``channel``, so the
kernel holds no generator state and copies, pickles and the vector env reproduce it bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kite_env._numba import JIT
from kite_env.envs.layout import (
    E_CONTROL_PERIOD,
    E_DIRECTION_BIAS,
    E_DIRECTION_TIME,
    E_FLOW_NOISE,
    E_FLOW_TIME,
    KS_DIRECTION_ESTIMATE,
    KS_FLOW_ESTIMATE,
    KS_NOISE_SEED,
    KS_STEPS,
)
from kite_env.plant.layout import A_FLOW

# splitmix64's constants (Steele, Lea and Flood 2014)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S11, _S27, _S30, _S31 = np.uint64(11), np.uint64(27), np.uint64(30), np.uint64(31)
_UNIT = 1.0 / 9007199254740992.0            # 2^-53: the top 53 bits of a uint64 as a fraction
CHANNELS = 16                                # noise draws a step may use

# the channels: one per measured quantity
N_AZIMUTH, N_ELEVATION, N_COURSE, N_ALPHA, N_BETA = 0, 1, 2, 3, 4
N_AZIMUTH_SPEED, N_ELEVATION_SPEED, N_SPEED, N_TENSION, N_FLOW_NORTH, N_FLOW_EAST = 5, 6, 7, 8, 9, 10


@njit(**JIT)
def _splitmix(z):
    z = z + _GOLDEN
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@njit(**JIT)
def standard_normal(seed, step, channel):
    """An N(0, 1) draw: Box-Muller on two splitmix64 outputs of the key (seed, step, channel)."""
    key = (np.uint64(seed) * _MIX1) ^ np.uint64(step * CHANNELS + channel)
    a = _splitmix(key)
    b = _splitmix(a)
    u1 = (float(a >> _S11) + 0.5) * _UNIT     # in (0, 1): the logarithm stays finite
    u2 = float(b >> _S11) * _UNIT
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(**JIT)
def noise(ks, channel):
    """The N(0, 1) draw of ``channel`` at the kite's current step."""
    return standard_normal(int(ks[KS_NOISE_SEED]), int(ks[KS_STEPS]), channel)


@njit(**JIT)
def update_estimates(ks, aux, ep, just_reset):
    """The flow direction and speed a kite can estimate, updated for this step; returns the
    direction estimate's unit vector ``(cos, sin)`` (north, east) and the flow speed estimate (m/s).

    A kite measures the flow at itself as its velocity over the ground (inertial navigation and
    acoustic positioning) minus its velocity through the water (a flow probe's speed, alpha and
    beta, turned by the attitude): the local flow, turbulence included, here with white noise of
    ``E_FLOW_NOISE`` on each horizontal component. Its horizontal part is low-passed twice: over
    ``E_DIRECTION_TIME`` for the direction, which the tide turns over hours, and over
    ``E_FLOW_TIME`` for the speed, which follows the tide and the depth. Both filters start from
    the reset's measurement and average all measurements until their memory is that long. (The
    tether's mean direction would not do: a kite flies its eights centred where it believes the
    flow to be, so it would only confirm its own belief.) A heading reference misaligned by
    ``E_DIRECTION_BIAS`` turns every measurement by that angle (clockwise seen from above), so
    the estimate settles that far off the truth and no averaging removes it."""
    f = aux[A_FLOW:A_FLOW + 2]
    sigma = ep[E_FLOW_NOISE]
    north = f[0] + sigma * noise(ks, N_FLOW_NORTH)
    east = f[1] + sigma * noise(ks, N_FLOW_EAST)
    if ep[E_DIRECTION_BIAS] != 0.0:
        cb, sb = math.cos(ep[E_DIRECTION_BIAS]), math.sin(ep[E_DIRECTION_BIAS])
        north, east = cb * north - sb * east, sb * north + cb * east
    d, v = KS_DIRECTION_ESTIMATE, KS_FLOW_ESTIMATE
    if just_reset:
        ks[d], ks[d + 1], ks[v], ks[v + 1] = north, east, north, east
    else:
        # the mean of the measurements so far until the filter's memory is that long, then the
        # low-pass: an early estimate leans on all it has, not on the reset's one measurement
        dt = ep[E_CONTROL_PERIOD]
        mean_weight = 1.0 / (ks[KS_STEPS] + 1.0)
        k_dir = max(1.0 - math.exp(-dt / ep[E_DIRECTION_TIME]), mean_weight)
        k_flow = max(1.0 - math.exp(-dt / ep[E_FLOW_TIME]), mean_weight)
        ks[d] += k_dir * (north - ks[d])
        ks[d + 1] += k_dir * (east - ks[d + 1])
        ks[v] += k_flow * (north - ks[v])
        ks[v + 1] += k_flow * (east - ks[v + 1])
    norm = math.sqrt(ks[d] * ks[d] + ks[d + 1] * ks[d + 1])
    if norm < 1e-12:                          # slack water: no direction to be had, keep north
        return 1.0, 0.0, 0.0
    return ks[d] / norm, ks[d + 1] / norm, math.sqrt(ks[v] * ks[v] + ks[v + 1] * ks[v + 1])
