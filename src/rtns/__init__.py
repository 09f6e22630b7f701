"""rtns: simulation of rocket-towed systems (rocket-towed nets, line-throwing rockets, line charges).

Public API::

    import rtns
    config = rtns.load_config(preset="paper-prototype", overrides=["numerics.t_end_s=3"])
    result = rtns.simulate(config)
    result.summary(); result.to_netcdf("result.nc")
"""

from rtns.config.loading import ConfigError, list_presets, load_config
from rtns.config.schema import SystemConfig
from rtns.results.result import Result
from rtns.simulate import RunWarning, SimulationError, simulate
from rtns.system.assembly import System, build_system

__all__ = [
    "ConfigError",
    "Result",
    "RunWarning",
    "SimulationError",
    "System",
    "SystemConfig",
    "build_system",
    "list_presets",
    "load_config",
    "simulate",
]
__version__ = "0.1.0"
