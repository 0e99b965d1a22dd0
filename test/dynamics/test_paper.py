"""
The paper's statements on Figs 6-10 (§4.2-4.3), checked on our models.

Each test quotes the statement it checks. Where our model does not reproduce
a statement, the test asserts what the model does and says so in its name
and docstring (``NOT REPRODUCED``); the reasons are in the final report /
README. Independent truths used: static equilibrium (reactions sum to the
applied force), the unreduced FE model (for the Craig-Bampton results),
and the lever rule.
"""

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose

from vibtx_ros import figures as figs
from vibtx_ros.dynamics.config import load_component, load_model
from vibtx_ros.dynamics.frf import force_transmissibility, natural_modes

N = 300  # points per curve


@pytest.fixture(scope='module')
def fig6():
    return figs.fig6(N)


@pytest.fixture(scope='module')
def fig7():
    return figs.fig7(N)


@pytest.fixture(scope='module')
def fig8():
    return figs.fig8(N)


def _max(curve, lo=0.0, hi=np.inf):
    m = (curve.f_hz >= lo) & (curve.f_hz <= hi)
    return float(curve.mag[m].max())


def _modes_below(model, f_max):
    p = model.partition()
    w2 = sla.eigh(p['Kff'], p['Mff'], eigvals_only=True)
    f = np.sqrt(np.abs(w2)) / (2 * np.pi)
    return np.sort(f[f < f_max])


# ------------------------------------------------------------------ §4.3: modes below 15 Hz
def test_rear_mounted_has_six_modes_below_15_hz():
    """§4.3, Fig. 9: "the presence of 6 modes below 15 Hz" (10 fixed-interface modes)."""
    f = _modes_below(load_model('rear_mounted', n_modes=10), 15.0)
    assert len(f) == 6, f


def test_front_mounted_has_five_modes_below_15_hz_not_reproduced():
    """
    §4.3, Fig. 10 claims 6 modes below 15 Hz; our front model has 5. NOT REPRODUCED.

    The tractor gives 4 (about 1.2, 2.1, 2.3 and 6.4 Hz) and the front weight
    only one more, its lateral sway (about 3 Hz): the short, stiff front links
    put the weight's vertical and roll modes near 23 and 30 Hz. The paper gives no
    front-linkage geometry, sections or machine; a heavier/wider machine or the
    lift cylinders' oil compliance (not modelled) would lower them.
    """
    f = _modes_below(load_model('front_mounted', n_modes=10), 15.0)
    assert len(f) == 5, f
    assert f[3] == pytest.approx(3.0, abs=0.5)   # lateral sway of the front weight


@pytest.mark.parametrize('config', ['rear_mounted', 'front_mounted', 'trailed'])
def test_craig_bampton_matches_full_model_below_30_hz(config):
    """Reduced (config: 10 fixed-interface modes, 15 for the trailer) vs unreduced FE."""
    red = _modes_below(load_model(config), 30.0)
    full = _modes_below(load_model(config, reduce=False), 30.0)
    assert len(red) == len(full)
    assert_allclose(red, full, rtol=0.01)


def test_damped_modes_of_coupled_model():
    """natural_modes (state space, with damping) agrees with the undamped eigenvalues."""
    model = load_model('rear_mounted')
    f, zeta = natural_modes(model.system, grounded=model.grounded)
    f_und = _modes_below(model, 15.0)
    assert_allclose(f[:6], f_und, rtol=0.02)
    assert np.all((zeta[:6] > 0.0) & (zeta[:6] < 0.4))


# ------------------------------------------------------------------ Fig. 6: rear linkage
def test_fig6_reactions_sum_to_the_applied_force():
    """Static equilibrium: the seven pivot reactions add up to the force on O."""
    sub = load_component('rear_mounted', 'rear_machine', variant='pivots')
    blocked = [f'rear_machine.P{i}.{c}' for i in range(1, 8)
               for c in ('x', 'y', 'z', 'rx', 'ry', 'rz')]
    T = force_transmissibility(sub, [1e-3], blocked, ['rear_machine.O.x', 'rear_machine.O.z'])
    for fin in ('x', 'z'):
        for c in ('x', 'z'):
            total = sum(T.get(f'rear_machine.P{i}.{c}', f'rear_machine.O.{fin}')[0]
                        for i in range(1, 8))
            assert total.real == pytest.approx(1.0 if c == fin else 0.0, abs=1e-6)


def test_fig6_only_vertical_forces_amplified_below_10_hz(fig6):
    """
    Fig. 6 statement.

    "in the range [...] lower than 10 Hz only the forces acting in vertical direction are
    amplified".
    """
    hor = [c for c in fig6.curves() if c.input.endswith('O.x')]
    ver = [c for c in fig6.curves() if c.input.endswith('O.z')]
    assert max(_max(c, hi=10.0) for c in hor) < 1.0
    assert max(_max(c, hi=10.0) for c in ver) > 1.5


def test_fig6_horizontal_and_vertical_forces_amplified_above_30_hz(fig6):
    """
    Fig. 6 statement.

    "amplification occurs for both horizontal and vertical forces at frequencies higher than 30
    Hz".
    """
    for fin in ('O.x', 'O.z'):
        cs = [c for c in fig6.curves() if c.input.endswith(fin)]
        assert max(_max(c, lo=30.0) for c in cs) > 1.2, fin


# ------------------------------------------------------------------ Fig. 7: front linkage
def test_fig7_vertical_force_on_c_amplified_at_a_in_both_directions(fig7):
    """
    Fig. 7 statement.

    "forces acting on C along the vertical direction are amplified at [...] A in both horizontal
    and vertical directions".
    """
    assert _max(fig7.curve('C.z', 'A.z')) > 1.5
    assert _max(fig7.curve('C.z', 'A.x')) > 1.5


def test_fig7_horizontal_force_on_c_amplified_vertically(fig7):
    """
    Fig. 7 statement.

    "forces acting on C along the horizontal direction are amplified in A [...] in the vertical
    direction".
    """
    assert _max(fig7.curve('C.x', 'A.z')) > 1.2


def test_fig7_horizontal_force_on_c_also_amplified_horizontally_not_reproduced(fig7):
    """
    Fig. 7 says "*only* in the vertical direction"; NOT REPRODUCED at A.x.

    A horizontal force on C reaches A horizontally one to one at low
    frequency (force balance on the machine, T = 1), so any fore-aft
    resonance amplifies it: here the machine's fore-aft mode on the axially
    stiff links (about 170 Hz) and a mild rise below 100 Hz.
    """
    c = fig7.curve('C.x', 'A.x')
    assert c.mag[0] == pytest.approx(1.0, abs=0.01)
    assert _max(c, hi=100.0) < 1.5
    assert _max(c, lo=100.0) > 2.0


# ------------------------------------------------------------------ Fig. 8: trailed machine
def test_fig8_vertical_force_on_d_amplified_at_p_in_both_directions(fig8):
    """
    Fig. 8 statement.

    "vertical forces are amplified at the connection point with the tractor in both horizontal and
    vertical directions".
    """
    assert _max(fig8.curve('D.z', 'P.z')) > 1.2
    assert _max(fig8.curve('D.z', 'P.x')) > 1.2


def test_fig8_horizontal_force_generally_attenuated_vertically(fig8):
    """
    Fig. 8 statement.

    "the horizontal forces are generally attenuated in the vertical direction": |T| < 1 over at
    least 90 % of the log-spaced 0.5-200 Hz band. The model has one narrow exception, the trailer
    frame's first bending mode (about 5 Hz).
    """
    c = fig8.curve('D.x', 'P.z')
    assert np.mean(c.mag < 1.0) > 0.9


def test_fig8_horizontal_force_transmitted_unattenuated_and_amplified_above_15_hz(fig8):
    """
    Fig. 8 statement.

    horizontal forces "are transmitted without attenuation in the horizontal direction, with a
    relevant amplification above 15 Hz".
    """
    c = fig8.curve('D.x', 'P.x')
    assert c.mag[0] == pytest.approx(1.0, abs=0.02)
    assert _max(c, lo=15.0) > 2.0


# ------------------------------------------------------------------ Figs 9, 10: coupled
@pytest.mark.parametrize('fn', [figs.fig9, figs.fig10])
def test_fig9_10_inertances_reduced_match_full_model(fn):
    """Inertances of the 10-mode reduced coupled model vs the unreduced one below 30 Hz."""
    fig = fn(150)
    model = load_model(fig.config, reduce=False)
    from vibtx_ros.dynamics.frf import receptance

    for c in fig.curves():
        f = c.f_hz[c.f_hz < 30.0]
        H = receptance(model.system, f, [c.output], [c.input],
                       grounded=model.grounded).to_inertance()
        assert_allclose(np.abs(c.value[:len(f)]), np.abs(H.data[:, 0, 0]), rtol=0.03)


def test_fig9_peaks_include_the_tractor_and_implement_modes():
    """
    §4.3 statement.

    "some of these resonances were observed in the transmissibilities of the component
    substructures": the seat inertance peaks at the tractor pitch/bounce modes and at the
    coupled implement bounce mode.
    """
    fig = figs.fig9(400)
    peaks = figs.peak_frequencies(fig.curve('O.z', 'z1').f_hz, fig.curve('O.z', 'z1').mag)
    assert any(1.0 < p < 2.5 for p in peaks)
    assert any(12.0 < p < 25.0 for p in peaks)
