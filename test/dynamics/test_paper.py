# SPDX-License-Identifier: Apache-2.0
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

from vibtx_ros.jobs import paper_figures as figs
from vibtx_ros.dynamics.config import load_component, load_model
from vibtx_ros.dynamics.frf import force_transmissibility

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
    p = model.state_space.part
    w2 = sla.eigh(p.Kff, p.Mff, eigvals_only=True)
    f = np.sqrt(np.abs(w2)) / (2 * np.pi)
    return np.sort(f[f < f_max])


# ------------------------------------------------------------------ §4.3: modes below 15 Hz
# The lift has two models (README "Lift hydraulics"): steel members, as in the paper's FE
# model (``*_steel.yaml``), and locked oil columns (the shipped default). beta_eff values
# from the configs' data: 0.98 GPa front, 1.02 GPa rear.
_LIFT = {'front_mounted': ('front_machine', 'lift_cylinder', 'Q'),
         'rear_mounted': ('rear_machine', 'lift_arm', 'O')}


def _with_beta(tmp_path, config, beta):
    """``config`` with every lift cylinder's beta_eff = ``beta`` Pa (hose walls rigid)."""
    sub, member, _ = _LIFT[config]
    path = tmp_path / f'{config}_{beta:g}.yaml'
    path.write_text(f'include: {config}.yaml\nname: {config}_beta\nsubstructures:\n'
                    f'  {sub}:\n    {member}:\n      hydraulic: {{oil_bulk_modulus: {beta}, '
                    f'hose_wall_modulus: 1.0e+15}}\n')
    return str(path)


def _bounce_and_roll(config, machine):
    """
    Return the machine's bounce and roll frequencies on the tractor, Hz.

    Of the coupled modes above the tractor's own (highest 6.4 Hz), the ones
    where the machine CoG moves most vertically and in roll.
    """
    model = load_model(config, n_modes=10)
    p = model.state_space.part
    w2, V = sla.eigh(p.Kff, p.Mff)
    f = np.sqrt(np.abs(w2)) / (2 * np.pi)
    dofs = list(p.free_names)
    sub, _, node = _LIFT[machine]
    keep = (f > 1.05 * max(_modes_below(load_model('tractor'), 15.0))) & (f < 60.0)
    z, rx = (np.abs(V[dofs.index(f'{sub}.{node}.{c}')][keep]) for c in ('z', 'rx'))
    return float(f[keep][np.argmax(z)]), float(f[keep][np.argmax(rx)])


def test_rear_mounted_has_six_modes_below_15_hz_with_the_steel_lift():
    """§4.3, Fig. 9: "the presence of 6 modes below 15 Hz" (10 fixed-interface modes)."""
    f = _modes_below(load_model('rear_mounted_steel', n_modes=10), 15.0)
    assert len(f) == 6, f


def test_rear_mounted_has_seven_modes_below_15_hz_with_the_hydraulic_lift_not_reproduced(
        tmp_path):
    """
    §4.3, Fig. 9 claims 6 modes below 15 Hz; with the lift's oil columns we find 7. NOT REPRODUCED.

    The harrow's bounce on the tractor, 18.2 Hz on the steel lift, drops to 9.0 Hz on
    the two rockshaft cylinders (beta_eff 1.02 GPa, 0.95 L each, 50.1 MN/m) and joins
    the six: 7 for any beta_eff from 0.5 GPa (bounce 7.0 Hz) to pure oil, 1.6 GPa (10.4 Hz).
    """
    assert len(_modes_below(load_model('rear_mounted', n_modes=10), 15.0)) == 7
    bounce, _ = _bounce_and_roll('rear_mounted', 'rear_mounted')
    steel, _ = _bounce_and_roll('rear_mounted_steel', 'rear_mounted')
    assert bounce < 15.0 < steel
    assert bounce == pytest.approx(steel / 2, rel=0.1)
    n_steel = len(_modes_below(load_model('rear_mounted_steel', n_modes=10), 15.0))
    for beta in (0.5e9, 1.6e9):    # the steel lift's modes plus the bounce, not a typed 7
        cfg = _with_beta(tmp_path, 'rear_mounted', beta)
        bounce, _ = _bounce_and_roll(cfg, 'rear_mounted')
        assert bounce < 15.0, (beta, bounce)
        assert len(_modes_below(load_model(cfg, n_modes=10), 15.0)) == n_steel + 1, beta


def test_front_mounted_has_five_modes_below_15_hz_with_the_steel_lift_not_reproduced():
    """
    §4.3, Fig. 10 claims 6 modes below 15 Hz; the steel-lift front model has 5. NOT REPRODUCED.

    The tractor gives 4 (about 1.2, 2.1, 2.3 and 6.4 Hz) and the front weight
    only one more, its lateral sway (about 3 Hz): the short, stiff front links and
    steel cylinders put the weight's vertical and roll modes near 23 and 30 Hz.
    """
    f = _modes_below(load_model('front_mounted_steel', n_modes=10), 15.0)
    assert len(f) == 5, f
    assert f[3] == pytest.approx(3.0, abs=0.5)   # lateral sway of the front weight


def test_front_mounted_has_seven_modes_below_15_hz_with_the_hydraulic_lift_not_reproduced(
        tmp_path):
    """
    §4.3, Fig. 10 claims 6 modes below 15 Hz; with the cylinders' oil columns we find 7.

    NOT REPRODUCED, narrowly. The oil (beta_eff 0.98 GPa, 0.69 L per cylinder,
    16.2 MN/m) halves the front weight's bounce, 22.8 -> 11.3 Hz, and its roll,
    29.7 -> 14.7 Hz: both join the five. The roll sits just under 15 Hz: with
    beta_eff above 1.04 GPa (in the plausible 0.5-1.2 GPa) it leaves and the
    count is the paper's 6; at pure oil, 1.6 GPa, the bounce is 13.4 Hz.
    """
    assert len(_modes_below(load_model('front_mounted', n_modes=10), 15.0)) == 7
    bounce, roll = _bounce_and_roll('front_mounted', 'front_mounted')
    assert bounce < roll < 15.0
    b_steel, r_steel = _bounce_and_roll('front_mounted_steel', 'front_mounted')
    assert 15.0 < b_steel < r_steel
    # Each count is derived, not typed: the steel lift's modes below 15 Hz (the tractor's
    # four and the weight's sway) plus the weight's bounce and roll where the oil puts them
    # below 15 Hz. The roll follows the oil column (a spring beta A^2 / V) in series with
    # the rest of the lift, 1 / f^2 = a + b / beta: fitted through 0.5 and 1.6 GPa, that law
    # predicts the rolls between and the beta_eff where the roll crosses 15 Hz.
    n_steel = len(_modes_below(load_model('front_mounted_steel', n_modes=10), 15.0))
    rolls = {}
    for beta in (0.5e9, 1.0e9, 1.1e9, 1.6e9):
        cfg = _with_beta(tmp_path, 'front_mounted', beta)
        n = len(_modes_below(load_model(cfg, n_modes=10), 15.0))
        bounce, rolls[beta] = _bounce_and_roll(cfg, 'front_mounted')
        assert bounce < 15.0 and n == n_steel + 1 + (rolls[beta] < 15.0), (beta, n, bounce,
                                                                           rolls[beta])
    lo, hi = 0.5e9, 1.6e9
    b = (rolls[lo] ** -2 - rolls[hi] ** -2) / (1 / lo - 1 / hi)
    a = rolls[hi] ** -2 - b / hi
    for beta in (1.0e9, 1.1e9):
        assert rolls[beta] == pytest.approx((a + b / beta) ** -0.5, rel=0.015), beta
    crossing = b / (15.0 ** -2 - a)
    assert 1.0e9 < crossing < 1.1e9, crossing      # the count falls from 7 to 6 there
    assert rolls[1.0e9] < 15.0 < rolls[1.1e9]


@pytest.mark.parametrize('config', ['rear_mounted', 'front_mounted', 'trailed',
                                    'rear_mounted_steel', 'front_mounted_steel'])
def test_craig_bampton_matches_full_model_below_30_hz(config):
    """Reduced (config: 10 fixed-interface modes, 15 for the trailer) vs unreduced FE."""
    red = _modes_below(load_model(config), 30.0)
    full = _modes_below(load_model(config, reduce=False), 30.0)
    assert len(red) == len(full)
    assert_allclose(red, full, rtol=0.01)


def test_damped_modes_of_coupled_model():
    """natural_modes (state space, with damping) agrees with the undamped eigenvalues."""
    model = load_model('rear_mounted')
    f, zeta = model.modes()
    f_und = _modes_below(model, 15.0)
    n = len(f_und)
    assert_allclose(f[:n], f_und, rtol=0.02)
    assert np.all((zeta[:n] > 0.0) & (zeta[:n] < 0.4))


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
@pytest.fixture(scope='module')
def fig7_steel():
    return figs.fig7(N, 'front_mounted_steel')


@pytest.mark.parametrize('which', ['fig7', 'fig7_steel'])
def test_fig7_vertical_force_on_c_amplified_at_a_in_both_directions(which, request):
    """
    Fig. 7 statement, with both lift models.

    "forces acting on C along the vertical direction are amplified at [...] A in both horizontal
    and vertical directions".
    """
    fig = request.getfixturevalue(which)
    assert _max(fig.curve('C.z', 'A.z')) > 1.5
    assert _max(fig.curve('C.z', 'A.x')) > 1.5


def test_fig7_horizontal_force_on_c_amplified_vertically_with_the_steel_lift(fig7_steel):
    """
    Fig. 7 statement, steel lift.

    "forces acting on C along the horizontal direction are amplified in A [...] in the vertical
    direction": at the front weight's bounce on a blocked A (17.6 Hz), |T| = 2.0.
    """
    assert _max(fig7_steel.curve('C.x', 'A.z')) > 1.2


def test_fig7_horizontal_force_on_c_attenuated_vertically_with_the_hydraulic_lift_not_reproduced(
        fig7):
    """
    Fig. 7 says a horizontal force on C is amplified at A vertically; NOT REPRODUCED with oil.

    On the oil columns the front weight's bounce on a blocked A moves to 8.5 Hz
    and takes the cylinders' loss factor (zeta 0.02 + 0.05 x its strain energy in
    them): a horizontal force on C reaches A.z at most 0.59 times (8.7 Hz),
    against 2.0 on the steel lift.
    """
    c = fig7.curve('C.x', 'A.z')
    assert _max(c) < 1.0
    assert 5.0 < c.f_hz[np.argmax(c.mag)] < 15.0


@pytest.mark.parametrize('which', ['fig7', 'fig7_steel'])
def test_fig7_horizontal_force_on_c_also_amplified_horizontally_not_reproduced(which, request):
    """
    Fig. 7 says "*only* in the vertical direction"; NOT REPRODUCED at A.x, with either lift.

    A horizontal force on C reaches A horizontally one to one at low
    frequency (force balance on the machine, T = 1), so any fore-aft
    resonance amplifies it: here the machine's fore-aft mode on the axially
    stiff links (about 170 Hz, 7.8 with oil, 8.3 with steel cylinders: the
    cylinders hardly take part) and a mild rise below 100 Hz.
    """
    c = request.getfixturevalue(which).curve('C.x', 'A.x')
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


@pytest.mark.parametrize('config', ['rear_mounted', 'rear_mounted_steel'])
def test_fig9_peaks_include_the_tractor_and_implement_modes(config):
    """
    §4.3 statement.

    "some of these resonances were observed in the transmissibilities of the component
    substructures": the seat inertance peaks at the tractor pitch/bounce modes and at the
    coupled implement bounce mode (9.0 Hz on the oil columns, 18.2 Hz on the steel lift).
    """
    fig = figs._coupled(config, 'rear_machine', 'O', 'Fig. 9', 'fig9', 400)
    peaks = figs.peak_frequencies(fig.curve('O.z', 'z1').f_hz, fig.curve('O.z', 'z1').mag)
    bounce, _ = _bounce_and_roll(config, 'rear_mounted')
    assert any(1.0 < p < 2.5 for p in peaks)
    assert any(abs(p - bounce) < 0.05 * bounce for p in peaks), (peaks, bounce)
