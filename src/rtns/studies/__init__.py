"""Dispersion and design studies of many flights on dask.distributed.

    import rtns
    from rtns.studies import dispersion, sweep
    config = rtns.load_config(preset="prototype")
    study = dispersion(config, ["thrust.scale=normal:1:0.01", "rocket.launch_angle_deg=normal:15:0.2"],
                       n=100, seed=1, out="out/dispersion", workers=2)
    study.dataset.range_m.std(); study.statistics["outputs"]["apex_m"]
    sweep(config, ["sections.front_transition.linear_density_kg_per_m=0.8,1.112,1.4"], out="out/sweep")
"""

from rtns.studies.dispersion import dispersion
from rtns.studies.distributions import Distribution
from rtns.studies.study import StudyResult
from rtns.studies.sweep import Parameter, sweep

__all__ = ["Distribution", "Parameter", "StudyResult", "dispersion", "sweep"]
