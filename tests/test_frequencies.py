"""Natural frequencies against closed forms: cantilever, torsion, axial, two-inertia system.

The assumed modes are the exact clamped-free eigenfunctions, so with the joint locked the
Rayleigh–Ritz frequencies equal the closed forms up to the quadrature of the modal
integrals (~1e-12): we assert 1e-8, far inside the 0.1 % the brief asks for, so a wrong
normalisation or a missing factor cannot hide.
"""

import numpy as np
import pytest

import flexoc

# (β_n L)² of a clamped-free Euler–Bernoulli beam (e.g. Blevins, table 8-1)
BETA_L_SQUARED = (3.5160, 22.0345, 61.6972)
# the same roots to more digits, to check at 1e-8
BETA_L = (1.8751040687119611, 4.6940911329741745, 7.8547574382376126)


def cantilever_robot(**modes):
    return flexoc.load_robot({
        "name": "cantilever",
        "joints": [{"type": "rigid"}],
        "links": [{"length": 1.5, "mass_per_length": 2.0, "EA": 3.0e6, "EIy": 40.0, "EIz": 90.0,
                   "GJ": 25.0, "rho_Ip": 1.0e-3, "modes": modes}],
    })


def test_cantilever_bending_frequencies():
    robot = cantilever_robot(bending_y=3, bending_z=3)
    f = robot.natural_frequencies(motors="locked")
    L, mu = 1.5, 2.0
    expected = []
    for EI in (90.0, 40.0):
        for published, exact in zip(BETA_L_SQUARED, BETA_L):
            fe = exact**2 / (2 * np.pi) * np.sqrt(EI / (mu * L**4))
            fp = published / (2 * np.pi) * np.sqrt(EI / (mu * L**4))
            expected.append(fe)
            assert np.min(np.abs(f - fp)) / fp < 1e-3          # the brief's 0.1 %, vs 5-digit table
    assert np.allclose(np.sort(f), np.sort(expected), rtol=1e-8, atol=0)


def test_cantilever_torsion_and_axial_frequencies():
    robot = cantilever_robot(torsion=2, axial=2)
    f = robot.natural_frequencies(motors="locked")
    L = 1.5
    torsion = [(2 * k - 1) * np.pi / (2 * L) * np.sqrt(25.0 / 1.0e-3) / (2 * np.pi) for k in (1, 2)]
    axial = [(2 * k - 1) * np.pi / (2 * L) * np.sqrt(3.0e6 / 2.0) / (2 * np.pi) for k in (1, 2)]
    assert np.allclose(np.sort(f), np.sort(torsion + axial), rtol=1e-8, atol=0)


def test_flexible_joint_rigid_link_two_inertia_frequency():
    """Spong joint, free motor: rotor B = n² J_r against link inertia J through spring k."""
    k, n, Jr, m, L, mj = 350.0, 12.0, 4.0e-3, 2.5, 0.9, 0.7
    robot = flexoc.load_robot({
        "name": "two_inertia",
        "joints": [{"type": "flexible", "stiffness": k, "gear_ratio": n, "rotor_inertia": Jr, "mass": mj}],
        "links": [{"rigid": True, "length": L, "mass_per_length": m / L}],
    })
    B, J = n**2 * Jr, m * L**2 / 3          # the joint mass sits on the axis: no inertia
    f = robot.natural_frequencies(motors="free")
    assert f[0] == 0.0
    assert f[1] == pytest.approx(np.sqrt(k * (1 / B + 1 / J)) / (2 * np.pi), rel=1e-12)
    locked = robot.natural_frequencies(motors="locked")
    assert locked[0] == pytest.approx(np.sqrt(k / J) / (2 * np.pi), rel=1e-12)


def test_frequencies_converge_from_above_as_modes_are_added():
    """Rayleigh–Ritz on nested subspaces: each frequency can only fall as modes are added,
    and the steps shrink (paper's single link, flexible joint, free motor)."""
    history = []
    for n in range(1, 7):
        robot = flexoc.load_robot("configs/paper_single_link.yaml", overrides={"links.1.modes.bending_y": n})
        history.append(robot.natural_frequencies()[1:4] if n >= 3 else robot.natural_frequencies()[1:])
    first = [h[0] for h in history]
    assert all(b <= a * (1 + 1e-12) for a, b in zip(first, first[1:]))
    steps = np.abs(np.diff(first))
    assert steps[-1] < 1e-3 * first[-1]
    assert steps[-1] < steps[0]
    second = [h[1] for h in history[1:]]
    assert all(b <= a * (1 + 1e-12) for a, b in zip(second, second[1:]))


def test_unstable_configuration_is_reported():
    """A rigid pendulum held upright is not a stable equilibrium."""
    robot = flexoc.load_robot({
        "name": "pendulum", "gravity": [0, -9.81, 0],
        "joints": [{"q0": float(np.pi / 2)}],
        "links": [{"rigid": True, "length": 1.0, "mass_per_length": 1.0}],
    })
    with pytest.raises(flexoc.ModelError, match="not a stable equilibrium"):
        robot.natural_frequencies()
    hanging = robot.natural_frequencies(q=[-np.pi / 2])
    assert hanging[0] == pytest.approx(np.sqrt(9.81 * 0.5 / (1 / 3)) / (2 * np.pi), rel=1e-12)
