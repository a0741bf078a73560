"""Parking a tidal kite through slack water: on the seabed, by buoyancy control.

The thesis's Deep Green carries a buoyancy control system "to e.g. handle slack water between
tides" (Jansson 2013, section 3.2). :class:`SeabedParking` uses it. When the supervisor of a
tidal cycle (``kite_env.evaluation.tidal``) parks the kite:

1. the buoyancy control floods a ballast tank until the kite weighs ``net_weight_fraction`` of
   its weight in water. It is modelled as lost buoyancy, the naval architect's way with a flooded
   compartment: the tank's volume stops displacing water, the mass and inertia stay;
2. the kite is levelled out (course +-90 deg on the tether sphere, the way it already heads
   sideways: the shorter turn) and flown level to the edge of the flow window, where the flow runs
   along the sphere and no longer drives the kite, which slows towards the speed of the flow.
   Centring the rudder in crosswind flight instead sends the kite straight on, twice as high on
   an up-going leg (towards the surface) and gliding into the seabed at metres a second on a
   down-going one. Once slow (under ``slow_speed_ratio`` times the flow) or touching the seabed,
   the rudder is centred, and the kite sinks onto the seabed, where it rests on the plant's seabed
   contact (``kite_env.plant.contact``) through slack water;
3. when the tide is back above the launch speed the supervisor relaunches it: the ballast is blown
   and the next flight starts from the flow-dependent initiation (thesis 6.3.1).

Without it a kite that is buoyant in flight (deep_green is, by 1.8 kN) rises on its tether at
slack water, and in water shallower than its tether sphere it breaks the surface.

The steering uses the design's identified turn-rate law ``chi_dot = -c1 v_a (delta - c0)``
(``configs/baseline/``, as the baseline does) to turn the course error into a rudder.

The supervisor asks a parking controller for two things: :meth:`SeabedParking.parked_design`
(the design as parked, its ballast taken on) and the rudder, ``__call__(t, x, loads) -> rad`` (the
controller of ``kite_env.simulate``).
"""

from __future__ import annotations

import math

from agents.controllers.baseline import baseline_config
from kite_env._config import check_number, merge_config
from kite_env.design.kite_design import KiteDesign, load_design
from kite_env.frames import rotation_t, sphere_rates_t, wrap_angle


class SeabedParking:
    """Ballast down and rest on the seabed; see the module docstring."""

    @classmethod
    def default_config(cls) -> dict:
        """The parking's declarative defaults (SI units, angles in degrees)."""
        return {
            "net_weight_fraction": 0.05,     # weight in water when parked, as a fraction of the kite's weight
            "level_course_deg": 90.0,        # the course flown (from "up"), to the side the kite heads
            "kp": 0.5,                       # 1/s, desired turn rate per rad of course error
            "authority": 0.95,               # fraction of the rudder used
            "slow_speed_ratio": 2.0,         # apparent speed over flow speed below which (or on the seabed) the rudder
                                             # is centred
        }

    def __init__(self, design: KiteDesign | str = "deep_green", config: dict | None = None):
        self.design = load_design(design) if not isinstance(design, KiteDesign) else design
        self.config = merge_config(self.default_config(), config, "parking")
        c = self.config
        self.net_weight_fraction = check_number("parking.net_weight_fraction", c["net_weight_fraction"], 0.0, 1.0,
                                                lo_open=True)
        self.level_course = math.radians(check_number("parking.level_course_deg", c["level_course_deg"], 0.0, 180.0))
        self.kp = check_number("parking.kp", c["kp"], 0.0, 10.0)
        self.authority = check_number("parking.authority", c["authority"], 0.0, 1.0, lo_open=True)
        self.slow_speed_ratio = check_number("parking.slow_speed_ratio", c["slow_speed_ratio"], 0.0, 100.0)
        law = baseline_config(self.design.name)
        self.c1, self.c0 = float(law["c1"]), float(law["c0"])

    @property
    def net_weight_n(self) -> float:
        """The parked kite's weight in water (N)."""
        return self.net_weight_fraction * self.design.weight_n

    @property
    def ballast_volume_m3(self) -> float:
        """Displacement the flooded ballast tank takes away (m^3); none for a kite already as heavy."""
        d = self.design
        return max(0.0, (d.buoyancy_n - d.weight_n + self.net_weight_n) / (d.water_density_kg_m3 * d.gravity_m_s2))

    def parked_design(self) -> KiteDesign:
        """The design with its ballast taken on (lost buoyancy: less displaced volume, same mass)."""
        return self.design.replace(volume_m3=self.design.volume_m3 - self.ballast_volume_m3)

    def __call__(self, t: float, x, loads: dict) -> float:
        """Rudder (rad): level out to the window's edge, centred once slow or on the seabed."""
        speed = loads["speed"]
        flow_speed = math.hypot(loads["flow_ned"][0], loads["flow_ned"][1])
        if speed < self.slow_speed_ratio * flow_speed or loads["contact_normal_n"] > 0.0 or flow_speed < 1e-6:
            return 0.0
        fc, fs = loads["flow_ned"][0] / flow_speed, loads["flow_ned"][1] / flow_speed
        r = rotation_t(x[9], x[10], x[11], x[12])
        v = (r[0] * x[0] + r[1] * x[1] + r[2] * x[2], r[3] * x[0] + r[4] * x[1] + r[5] * x[2],
             r[6] * x[0] + r[7] * x[1] + r[8] * x[2])
        _, _, course = sphere_rates_t(x[3], x[4], x[5], *v, fc, fs)
        target = math.copysign(self.level_course, math.sin(course))
        error = wrap_angle(target - course)
        limit = self.authority * self.design.rudder.max_deflection_rad
        return min(max(self.c0 - self.kp * error / (self.c1 * speed), -limit), limit)
