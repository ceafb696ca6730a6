"""Interface reduction by characteristic constraint modes (coarse preset)."""
from __future__ import annotations

import dataclasses
import re

import numpy as np

import pytest

from davi.model import craig_bampton as cb
from davi.model import fuselage as fz
from davi.model.interface_modes import interface_reduced_basis


def free_free_elastic_hz(red, basis):
    from scipy.linalg import eigh
    phi = np.hstack([cb.rigid_fields(red.node_positions, red.center_of_mass), basis])
    K, M = red.fem.GetStiffnessMatrix(), red.fem.GetMassMatrix()
    w2 = eigh(phi.T @ (K @ phi), phi.T @ (M @ phi), eigvals_only=True)
    return np.sqrt(np.abs(w2[6:])) / (2 * np.pi)


def test_all_cc_modes_span_the_craig_bampton_basis(red):
    """Keeping all 30 CC modes is a change of coordinates: the same free-free frequencies."""
    K, M = red.fem.GetStiffnessMatrix(), red.fem.GetMassMatrix()
    basis, freq = interface_reduced_basis(K, M, red.modes, cb.N_STATIC, cb.N_STATIC)
    assert np.all(np.diff(freq) >= 0) and freq[0] > 0
    np.testing.assert_allclose(free_free_elastic_hz(red, basis)[:20], free_free_elastic_hz(red, red.modes)[:20],
                               rtol=1e-6)


def test_fewer_cc_modes_bound_the_frequencies_from_above_and_keep_pads_rigid(params, red, session_cache):
    """A subspace of the basis (Rayleigh-Ritz): every frequency >= the full basis's; pads still move rigidly."""
    cc = cb.reduce_fuselage(dataclasses.replace(params, interface_modes=12), cache_dir=session_cache,
                            log=lambda msg: None)
    assert cc.modes.shape[1] == red.modes.shape[1] - cb.N_STATIC + 12
    assert cc.cache_key != red.cache_key
    full, reduced = free_free_elastic_hz(red, red.modes)[:15], free_free_elastic_hz(cc, cc.modes)[:15]
    assert np.all(reduced >= full * (1 - 1e-9))
    assert np.max(reduced / full - 1) > 1e-6      # something was dropped
    for name, nodes in cc.interfaces.items():        # rigid pad motion: in the span of the 6 rigid fields
        rigid = cb.rigid_fields(cc.node_positions[nodes], cc.node_positions[nodes].mean(axis=0))
        u = np.vstack([cc.modes[3 * nodes + k] for k in range(3)])   # rows x..., y..., z...
        r = np.vstack([rigid[k::3] for k in range(3)])
        coef, *_ = np.linalg.lstsq(r, u, rcond=None)
        assert np.linalg.norm(r @ coef - u) <= 1e-8 * max(np.linalg.norm(u), 1e-30), name


def test_interface_modes_out_of_range_is_bad_input(tmp_path):
    from davi.model.params_base import ParameterError
    text, n = re.subn(r"(?m)^interface_modes = \d+", "interface_modes = 31", (fz.data_dir() / "fuselage.toml").read_text())
    assert n == 1
    path = tmp_path / "fuselage.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match="interface_modes"):
        fz.load_fuselage_params(path)
