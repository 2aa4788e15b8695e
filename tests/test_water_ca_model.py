"""The hydrodynamic Coriolis matrix C_A of eq. 31 under each ``WTR_CA_MODEL``
(:class:`amsim.physics.water.CaModel`): Fossen's (the default), as printed, none.

The rest of the vessel model is in ``test_physics.py``; the sail rows of Table 5 under
each model are in ``test_paper.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from amsim.params import Params, kernel
from amsim.physics import water
from amsim.physics.water import CaModel

SETTINGS = settings(derandomize=True, deadline=None, max_examples=60,
                    suppress_health_check=[HealthCheck.too_slow])

P = Params()
M_KG, IZ = P.air.mass_kg, P.air.Izz_kg_m2
X_UDOT, Y_VDOT = -2.45, -6.06  # Table 2


def _ca(model: CaModel, **changes) -> tuple:
    return kernel(dataclasses.replace(P.water, ca_model=float(model), **changes))


def _run(x, u, n, wp, dt=1.0 / 400.0):
    for _ in range(n):
        x = water.step(x, u, wp, M_KG, IZ, dt)
    return x


def test_default_is_fossen():
    assert P.water.ca_model == CaModel.FOSSEN
    assert kernel(P.water).ca_model == 0.0


@pytest.mark.parametrize("nu", [(0.35, -0.05, 0.2), (-0.3, 0.1, -0.4), (1.0, 0.5, 0.0)])
def test_ca_model_selects_c_a(nu):
    """C_RB(nu) nu + C_A(nu) nu written out from eq. 23 and the three C_A (x_g = Y_rdot
    = N_vdot = 0): C_RB is the same in all three."""
    u, v, r = nu
    nu = np.array(nu)
    c_rb = np.array([-M_KG * v * r, M_KG * u * r, 0.0])
    expected = {
        CaModel.FOSSEN: c_rb + np.array([Y_VDOT * v * r, -X_UDOT * u * r,
                                         -Y_VDOT * v * u + X_UDOT * u * v]),
        CaModel.AS_PRINTED: c_rb + np.array([0.0, -X_UDOT * u * r, X_UDOT * u * v]),
        CaModel.NONE: c_rb,
    }
    for model, c in expected.items():
        np.testing.assert_allclose(water.coriolis(nu, nu, _ca(model), M_KG), c,
                                   rtol=1e-12, atol=1e-15, err_msg=model.name)


def test_as_printed_uses_the_printed_coefficient():
    """As printed, C_A(0,2) = -C_A(2,0) = Y_v|v| + Y_r|r| literally: WTR_Y_VV itself (this
    model has no Y_r|r|). Fossen's C_A does not use it."""
    nu = np.array([0.35, -0.05, 0.2])
    u, r = nu[0], nu[2]
    base = water.coriolis(nu, nu, _ca(CaModel.AS_PRINTED), M_KG)
    got = water.coriolis(nu, nu, _ca(CaModel.AS_PRINTED, Y_vv_kg_m=-2.0), M_KG)
    np.testing.assert_allclose(got - base, [-2.0 * r, 0.0, 2.0 * u], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(water.coriolis(nu, nu, _ca(CaModel.FOSSEN, Y_vv_kg_m=-2.0), M_KG),
                                  water.coriolis(nu, nu, _ca(CaModel.FOSSEN), M_KG))


def test_munk_moment_per_ca_model():
    """Steady surge and sway, no yaw rate: the yaw moment is Fossen's Munk moment
    (Y_vdot - X_udot) u v = -3.61 u v, as printed -X_udot u v = +2.45 u v, or none."""
    u, v = 0.35, 0.05
    x = np.array([0.0, 0.0, 0.0, u, v, 0.0])
    inertia = IZ + 0.12  # I_z - N_rdot
    for model, n_uv in ((CaModel.FOSSEN, Y_VDOT - X_UDOT), (CaModel.AS_PRINTED, -X_UDOT),
                        (CaModel.NONE, 0.0)):
        rdot = water.derivatives(0.0, x, np.zeros(water.N_INPUT), _ca(model), M_KG, IZ)[5]
        assert rdot * inertia == pytest.approx(n_uv * u * v, abs=1e-12), model.name


def test_ca_model_changes_the_path():
    """The same pump thrusts (a turn) for 10 s: three different paths, metres apart; the
    default parameters are Fossen's, bit for bit."""
    u = np.zeros(water.N_INPUT)
    u[0], u[1] = 1.5, 0.5
    ends = {m: _run(np.zeros(6), u, 4000, _ca(m)) for m in CaModel}
    pairs = [(a, b) for a in CaModel for b in CaModel if a < b]
    assert min(np.linalg.norm(ends[a][:2] - ends[b][:2]) for a, b in pairs) > 1.0
    np.testing.assert_array_equal(_run(np.zeros(6), u, 4000, kernel(P.water)),
                                  ends[CaModel.FOSSEN])


nu_strategy = st.tuples(st.floats(-2, 2), st.floats(-1, 1), st.floats(-2, 2)).filter(
    lambda v: max(abs(c) for c in v) > 1e-3)


@SETTINGS
@given(nu_strategy, st.floats(-0.1, 0.1), st.floats(-2.0, 0.0), st.floats(-0.5, 0.5),
       st.sampled_from(CaModel))
def test_no_c_a_does_work(nu, x_g, quad, cross, model):
    """Every C_A is skew-symmetric, so C_RB + C_A does no work: nu^T C nu = 0 and the
    power is the damping's alone, -nu^T D nu."""
    wp = _ca(model, x_g_m=x_g, X_uu_kg_m=quad, Y_vv_kg_m=quad, N_rr_kg_m2=quad,
             Y_rdot_kg_m=cross, N_vdot_kg_m=cross)
    x = np.zeros(6)
    x[3:6] = nu
    assert abs(x[3:6] @ water.coriolis(x[3:6], x[3:6], wp, M_KG)) < 1e-12
    xdot = water.derivatives(0.0, x, np.zeros(water.N_INPUT), wp, M_KG, IZ)
    power = x[3:6] @ water.mass_matrix(wp, M_KG, IZ) @ xdot[3:6]
    assert power == pytest.approx(-(x[3:6] @ water.damping(x[3:6], wp)), rel=1e-9, abs=1e-12)
