"""rtns: simulation of rocket-towed systems (rocket-towed nets, line-throwing rockets, line charges).

Public API::

    import rtns
    config = rtns.load_config(preset="paper-prototype", overrides=["numerics.t_end_s=3"])
    result = rtns.simulate(config)
    result.summary(); result.to_netcdf("result.nc")

The names load on first use, so that ``import rtns`` (and the command line's start) does not wait for numba.
"""

from importlib import import_module

_PUBLIC = {
    "ConfigError": "rtns.config.errors",
    "list_presets": "rtns.config.loading",
    "load_config": "rtns.config.loading",
    "SystemConfig": "rtns.config.schema",
    "Result": "rtns.results.result",
    "RunWarning": "rtns.simulation",
    "SimulationError": "rtns.simulation",
    "simulate": "rtns.simulation",
    "System": "rtns.system.assembly",
    "build_system": "rtns.system.assembly",
}
__all__ = sorted(_PUBLIC)
__version__ = "0.1.0"


def __getattr__(name: str):
    if name in _PUBLIC:
        value = getattr(import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rtns' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
