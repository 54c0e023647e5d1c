"""Modal analysis (section 3) against an independent continuum model and invariants."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from stackercrane import Crane, ParameterError

from reference.crane_inputs import crane_arguments, reference_frequencies


def reference(crane: Crane, count: int = 4) -> np.ndarray:
    """First flexible frequencies (Hz) of the Hermite-FE Euler-Bernoulli mast."""
    return reference_frequencies(crane, count)


def refined(factor: int) -> list[int]:
    return [4 * factor, 12 * factor, 30 * factor]


@pytest.mark.parametrize("load", [1.0, 22.0, 44.0])
def test_converges_to_continuum_as_one_over_n_squared(paper_crane, load):
    crane = paper_crane.with_load_position(load)
    ref = reference(crane)
    errors = []
    for factor in (1, 2, 4, 8):
        f = crane.model(elements=refined(factor)).modes(5).frequencies_hz[1:5]
        errors.append(np.abs(f - ref) / ref)
    errors = np.array(errors)
    # better than 0.1 % on the first four flexible frequencies once refined
    assert np.all(errors[1:] < 1e-3)
    assert np.all(errors[-1] < 1e-4)
    # error ratio per halving of the element length close to 4 (second order)
    ratios = errors[:-1] / errors[1:]
    assert np.all((ratios > 3.0) & (ratios < 5.5))


def test_low_frequencies_converge_monotonically_up_to_a_thousand_dof(paper_crane):
    crane = paper_crane.with_load_position(44.0)
    previous = None
    for factor in (1, 2, 4, 8, 16, 21):
        model = crane.model(elements=refined(factor))
        f = model.modes(5).frequencies_hz[1:5]
        if previous is not None:
            assert np.all(f < previous), model.dof  # from above, strictly
        previous = f
    assert model.dof >= 960
    ref = reference(crane)
    np.testing.assert_allclose(previous, ref, rtol=2e-5)


def test_dense_eigh_fails_where_the_svd_formulation_does_not(paper_crane):
    """Documents why the modes are not computed with eigh(S, M)."""
    crane = paper_crane.with_load_position(44.0)
    model = crane.model(elements=refined(20))  # N_d = 922
    ref = reference(crane, 1)[0]
    ours = model.modes(2).frequencies_hz[1]
    assert abs(ours - ref) / ref < 2e-5
    lam = scipy.linalg.eigh(model.stiffness_matrix, model.mass_matrix, eigvals_only=True)
    naive = np.sqrt(np.abs(lam[:2])) / (2 * np.pi)
    # the naive solution loses the rigid mode or the first mode by far more
    assert max(naive[0], abs(naive[1] - ref) / ref) > 1e-3


@pytest.mark.parametrize("factor", [1, 24])
def test_mass_orthonormality_and_modal_stiffness(paper_crane, factor):
    model = paper_crane.model(elements=refined(factor), load_position=22.0)
    modes = model.modes()
    P = modes.shapes
    G = P.T @ (model.node_masses[:, None] * P)
    assert np.abs(G - np.eye(model.dof)).max() < 1e-10
    # modal stiffness in hinge coordinates, where the strain energy is diagonal
    K = modes.hinge_rotations.T @ (model.hinge_stiffness[:, None] * modes.hinge_rotations)
    w2 = modes.omega**2
    scale = np.sqrt(np.outer(w2, w2)) + 1e-300
    off = K - np.diag(w2)
    off[0, 0] = K[0, 0]
    assert np.abs(off / np.where(scale > 0, scale, 1.0)).max() < 1e-9


def test_modes_satisfy_the_eigenproblem_on_a_coarse_model(paper_crane):
    model = paper_crane.model(elements=[2, 5, 9], load_position=30.0)
    modes = model.modes()
    M, S = model.mass_matrix, model.stiffness_matrix
    lam = scipy.linalg.eigh(S, M, eigvals_only=True)
    np.testing.assert_allclose(np.sqrt(np.abs(lam[1:])), modes.omega[1:], rtol=1e-8)
    R = S @ modes.shapes - M @ modes.shapes * modes.omega**2
    assert np.abs(R).max() < 1e-7 * np.abs(S).max()
    PtSP = modes.shapes.T @ S @ modes.shapes
    np.testing.assert_allclose(np.diag(PtSP), modes.omega**2, rtol=1e-7, atol=1e-6)


def test_rigid_mode_and_modal_force(paper_crane):
    model = paper_crane.model()
    modes = model.modes()
    assert modes.rigid[0] and not modes.rigid[1:].any()
    assert modes.omega[0] == 0.0 and np.all(np.diff(modes.omega) > 0)
    np.testing.assert_allclose(modes.shapes[:, 0], 1 / np.sqrt(model.total_mass), rtol=1e-14)
    phi = modes.modal_force(model.force_vector())
    np.testing.assert_allclose(phi, modes.shapes[0], rtol=1e-15)
    # flexible modes carry no momentum
    momentum = model.node_masses @ modes.shapes[:, 1:]
    assert np.abs(momentum).max() < 1e-12 * np.sqrt(model.total_mass)


def test_shapes_at_any_height_match_nodes_and_kinematics(paper_crane):
    model = paper_crane.model(elements=[2, 4, 7])
    modes = model.modes()
    np.testing.assert_allclose(modes.displacement(model.node_heights), modes.shapes, atol=1e-12)
    z = np.linspace(0, 45, 37)
    np.testing.assert_allclose(
        modes.displacement(z), model.displacement_operator(z) @ modes.shapes, atol=1e-9
    )
    np.testing.assert_allclose(
        modes.inclination(z), modes.displacement(z) - modes.shapes[0], atol=1e-12
    )
    assert np.all(modes.displacement([45.0])[0, 1:] > 0)  # sign convention


def test_first_mode_shape_matches_continuum(paper_crane):
    from reference.beam_fe import beam_mode_shape

    crane = paper_crane.with_load_position(22.0)
    z = np.linspace(0, 45, 19)
    _, ref_shape, _ = beam_mode_shape(
        *crane_arguments(crane),
        mode=1,
        heights=z,
    )
    shape = crane.model(elements=refined(8)).modes(3).displacement(z)[:, 1]
    shape = shape / np.abs(shape).max()
    np.testing.assert_allclose(shape, ref_shape, atol=2e-4)


def test_truncation_and_count(paper_crane):
    model = paper_crane.model()
    full = model.modes()
    part = model.modes(count=5)
    np.testing.assert_allclose(part.omega, full.omega[:5], rtol=1e-13)
    t = full.truncated(3)
    assert t.count == 4 and t.shapes.shape == (model.dof, 4)
    with pytest.raises(ParameterError, match="count"):
        model.modes(count=0)
    with pytest.raises(ParameterError, match="count"):
        model.modes(count=model.dof + 1)
    with pytest.raises(ParameterError, match="flexible"):
        full.truncated(model.dof)


def test_rotary_inertia_modes_are_orthonormal_in_the_full_mass_matrix(paper_crane):
    model = paper_crane.model(elements=[3, 6, 12], rotary_inertia=True)
    modes = model.modes()
    G = modes.shapes.T @ model.mass_matrix @ modes.shapes
    assert np.abs(G - np.eye(model.dof)).max() < 1e-9
    lam = scipy.linalg.eigh(model.stiffness_matrix, model.mass_matrix, eigvals_only=True)
    np.testing.assert_allclose(np.sqrt(np.abs(lam[1:6])), modes.omega[1:6], rtol=1e-7)


def test_payload_lowers_the_first_frequency(paper_crane):
    light = paper_crane.with_load_position(44.0)
    heavy = Crane.from_dict(
        {
            **light.to_dict(),
            "lifting_carriage": {**light.to_dict()["lifting_carriage"], "payload": 2400.0},
        }
    )
    assert heavy.model().modes(2).omega[1] < light.model().modes(2).omega[1]
