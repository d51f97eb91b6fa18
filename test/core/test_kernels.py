"""The compiled and the numpy interaction kernels agree (numba is optional)."""

import math

import numpy as np
import pytest

from cormcts_ros.planner import kernels

numba = pytest.importorskip("numba", reason="numba (the optional 'fast' extra) is not installed")
COMPILED = numba.njit(kernels._interaction_loops)  # compiled once, on first call


def random_case(rng, n=20, m=8):
    s_e = np.cumsum(rng.uniform(0.5, 3.5, n)) + rng.uniform(-5, 5)
    d_e = np.linspace(rng.uniform(-0.2, 0.2), rng.choice([0.0, 3.5]), n)
    v_e = rng.uniform(0, 14, n)
    s_a = rng.uniform(-60, 120, m)[None, :] + np.cumsum(rng.uniform(0.0, 3.5, (n, m)), axis=0)
    v_a = rng.uniform(0, 14, (n, m))
    agent_d = rng.choice([0.0, 3.5, 7.0], m) + rng.uniform(-0.3, 0.3, m)
    hls = np.full(m, 4.5)
    hws = np.full(m, 1.8)
    corr = hws + 0.3
    start_s = s_a[0] - rng.uniform(0, 3, m)
    start_v = v_a[0]
    follower = start_s < s_e[0] - 1.0
    return (s_e, d_e, v_e, s_a, v_a, agent_d, hls, hws, corr, follower, start_s, start_v,
            float(s_e[0] - 1.0), float(d_e[0]), float(v_e[0]), bool(rng.random() < 0.5),
            2.0, 1.0, 4.0, 0.5, 2.0, 150.0)


@pytest.mark.parametrize("seed", range(200))
def test_numba_and_numpy_kernels_agree(seed):
    args = random_case(np.random.default_rng(seed))
    reference = kernels.interaction_numpy(*args)
    compiled = COMPILED(*args)
    assert compiled[2] == reference[2]
    for a, b in zip(compiled[:2], reference[:2]):
        assert (math.isinf(a) and math.isinf(b)) or a == pytest.approx(b, rel=1e-12, abs=1e-12)


def test_backend_is_reported():
    assert kernels.BACKEND in ("numba", "numpy")
