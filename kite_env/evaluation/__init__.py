"""Evaluation of controllers: benchmark scenarios and suites, their metrics, power curves and
annual energy, tidal cycles, the executors that run them (local processes, Ray) and reports."""

from kite_env.evaluation.benchmark import aggregate, load_suite, run_episode, run_suite
from kite_env.evaluation.energy import PowerCurve, annual_energy, power_curve
from kite_env.evaluation.tidal import run_tidal_cycle

__all__ = ["load_suite", "run_episode", "run_suite", "aggregate", "PowerCurve", "power_curve", "annual_energy",
           "run_tidal_cycle"]
