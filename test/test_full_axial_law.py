"""The full model's one axial law (kernel.material_at, through FullArmModel.material)
against the bellows law written out here from its definition: the force balance
p A_eff = k L (eps + eps^2 / (2 eps_s)) solved for the free strain eps, the stiffness
EA = k L (1 + eps / eps_s), linear (eps = p A_eff / (k L), EA = k L) without eps_s; the
stiffening tension p A_s - rho A_f V^2; each element takes its bellows' values."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bha_ros.model.build import build_model
from bha_ros.model.full import FullArmModel
from bha_ros.model.full.params import FullParams

PRESSURES_PA = np.array([0.0, 0.2, 0.5, 0.8, 1.2, 1.5]) * 1e5  # one per bellows, up to the hardware's 1.5 bar


def _law(params: FullParams, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(6,) free strain, EA (N) and stiffening tension (N) per bellows."""
    k_l = params.axial_stiffness_n_m * np.repeat(np.asarray(params.section_lengths_m), 3)  # N, per bellows
    force = p * params.effective_area_m2
    es = params.axial_stiffening_strain
    if es is None:
        eps, ea = force / k_l, k_l
    else:  # the positive root of eps^2 / (2 es) + eps - force / k_l = 0
        eps = es * (np.sqrt(1.0 + 2.0 * force / (es * k_l)) - 1.0)
        ea = k_l * (1.0 + eps / es)
        np.testing.assert_allclose(k_l * (eps + eps**2 / (2.0 * es)), force, rtol=1e-12, atol=1e-9)
    flow = params.air_density_kg_m3 * params.flow_area_m2 * np.asarray(params.flow_velocity_m_s) ** 2
    return eps, ea, p * params.stiffening_area_m2 - flow


@pytest.mark.parametrize("variant", ["arm.yaml", "stiffening"])
def test_element_constants_follow_the_axial_law(variant):
    params = build_model("config/arm.yaml").params
    if variant == "stiffening":  # the seed paper's terms, off in arm.yaml: eps_s and A_s set
        params = replace(params, axial_stiffening_strain=0.35, stiffening_area_m2=1.5e-3)
    model = FullArmModel(params)
    eps, ea, tension = _law(params, PRESSURES_PA)
    assert eps.max() > 0.05  # a real elongation at 1.5 bar, the law's range exercised
    mat = model.material(PRESSURES_PA)
    bellows = model.layout.element_bellows
    np.testing.assert_allclose(mat.eps_rest, eps[bellows], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(mat.ea, ea[bellows], rtol=1e-12)
    np.testing.assert_allclose(mat.n_stiff, tension[bellows], rtol=1e-12, atol=1e-12)
    if variant == "stiffening":
        pressurised = PRESSURES_PA[bellows] > 0.0
        assert (mat.ea[pressurised] > model.material(np.zeros(6)).ea[pressurised]).all()  # stiffer under pressure
