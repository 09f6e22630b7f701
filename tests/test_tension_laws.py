"""Theory tier: the paper's hysteresis law (eq. 41) as the kernel applies it, seen in the sampled output."""

from __future__ import annotations

import numpy as np

import rtns
from chains import config, element_strain, hysteresis_law, node, numerics, segment

A = 0.37  # net belts, Table 1


def test_paper_hysteresis_branches_follow_the_sign_of_the_stretch_rate():
    mass, ea, rest = 1.0, 1.0e4, 1.0  # ω = √(EA/(l0·m)) = 100 rad/s
    # a mass hanging from a fixed node, starting 1 % stretched and moving down at 1 m/s: it stretches
    # (loading branch), rebounds on the softer unloading branch, flies slack and falls back, three times in
    # 0.35 s. (Later it sticks: at a strain between mg/EA and mg/(a·EA) the loading branch pulls it up and
    # the unloading branch lets it fall, so the branch chatters every step and the mass creeps down at a
    # rate proportional to dt: strain +5.5e-5 per second at dt = 1e-4, 5.6e-7 at 1e-6, mg/EA being 9.8e-4.)
    nodes = [node(0.0, 0.0, 0.0, fixed=True), node(mass, 0.0, -1.01 * rest, vy=-1.0)]
    result = rtns.simulate(config(nodes, [segment(ea, rest, hysteresis_law(A))],
                                  num=numerics(0.35, dt=1e-4, output_interval=1e-4)))
    ds = result.dataset
    strain = element_strain(ds)[:, 0]
    dx = ds.node_x.values[:, 1] - ds.node_x.values[:, 0]
    dy = ds.node_y.values[:, 1] - ds.node_y.values[:, 0]
    rate = (ds.node_vx.values[:, 1] * dx + ds.node_vy.values[:, 1] * dy) / np.hypot(dx, dy)  # dl/dt
    tension = ds.tension.values[:, 0]
    # The sampled tension is computed from the sampled state, so the law must hold to round-off (the strain
    # here is recomputed from positions: relative error ~1e-13 at ε ~ 1e-2). Samples with |dl/dt| at
    # round-off level could take either branch and are left out.
    clear = np.abs(rate) > 1e-9 * np.abs(rate).max()
    stretching = clear & (rate > 0) & (strain > 0)
    contracting = clear & (rate < 0) & (strain > 0)
    assert stretching.sum() > 100 and contracting.sum() > 100
    np.testing.assert_allclose(tension[stretching], ea * strain[stretching], rtol=1e-9)
    np.testing.assert_allclose(tension[contracting], A * ea * strain[contracting], rtol=1e-9)
    assert np.all(tension[strain <= 0] == 0.0)  # tension only
    # three loading → unloading switches (and back, after each slack flight) were seen
    taut = clear & (strain > 0)
    branch = np.sign(rate[taut])
    switches = np.count_nonzero(np.diff(branch) != 0)
    assert switches >= 5
