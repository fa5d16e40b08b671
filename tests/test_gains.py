"""Gains: validation, broadcasting, sizes."""

import numpy as np
import pytest

from holoforce.control import Gains
from holoforce.exceptions import GainError


def test_defaults_are_the_papers_and_broadcast_to_any_size():
    g = Gains().resolve(3, 2, 5, theta0=np.zeros(5), M=np.ones(5))
    np.testing.assert_allclose(g.K, 20 * np.eye(3))
    np.testing.assert_allclose(g.Lambda_m, 10 * np.eye(3))
    np.testing.assert_allclose(g.Pm, 5 * np.eye(3))
    np.testing.assert_allclose(g.Lambda_f, 10 * np.eye(2))
    np.testing.assert_allclose(g.Gamma, 0.5 * np.eye(5))
    assert (g.kf, g.k_theta, g.km, g.gamma, g.rho4, g.epsilon) == (20, 5, 5, 2, 5, 0.5)
    assert g.delta == 0.1 and g.sizes == (3, 2, 5)
    np.testing.assert_allclose(g.Kp, 100 * np.eye(3))
    np.testing.assert_allclose(g.Kd, 20 * np.eye(3))
    assert g.ki == 20


def test_paper_gains_and_readings():
    g = Gains.paper()
    assert (g.rho4, g.delta) == (5.0, 0.1)
    np.testing.assert_allclose(g.M, [4.3075, 1.05, 1.05, 3.15, 0.4, 1.0])
    np.testing.assert_allclose(g.theta0, [4, 1, 1, 3, 0, 0])
    g2 = Gains.paper("delta")
    assert (g2.rho4, g2.delta) == (1.0, 5.0)
    with pytest.raises(GainError, match="reading"):
        Gains.paper("rho")


def test_vectors_are_diagonals_and_matrices_are_kept():
    K = np.array([[3.0, 1.0], [1.0, 2.0]])
    g = Gains(K=K, Gamma=[1.0, 2.0, 3.0]).resolve(2, 1, 3, theta0=np.zeros(3), M=np.ones(3))
    np.testing.assert_allclose(g.K, K)
    np.testing.assert_allclose(g.Gamma, np.diag([1.0, 2.0, 3.0]))


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"K": -1.0}, "K must be positive definite"),
        ({"K": [[1.0, 2.0], [0.0, 1.0]]}, "K must be symmetric"),
        ({"K": [[1.0, 2.0], [2.0, 1.0]]}, "K must be positive definite"),
        ({"Lambda_f": np.zeros((2, 3))}, "square"),
        ({"Pm": np.nan}, "NaN"),
        ({"kf": 0.0}, "kf must be finite and > 0"),
        ({"gamma": -2.0}, "gamma"),
        ({"km": -1.0}, "km must be finite and ≥ 0"),
        ({"epsilon": 0.0}, "epsilon"),
        ({"delta": -0.1}, "delta"),
        ({"Gamma": 0.0}, "no_adaptation"),
        ({"Q": -np.eye(4)}, "semidefinite"),
        ({"K": np.eye(2), "Pm": np.eye(3)}, "K and Pm must have the same size"),
        ({"M": [1.0, -1.0]}, "M_i must be > 0"),
        ({"M": [1.0, 1.0], "theta0": [0.5, 1.0]}, r"\|θ̂_i\(0\)\| < M_i"),
        ({"K": "big"}, "K must be a number"),
    ],
)
def test_bad_gains_name_the_problem(changes, match):
    with pytest.raises(GainError, match=match):
        Gains(**changes)


def test_sizes_are_checked_against_the_problem():
    with pytest.raises(GainError, match=r"gain K \(K\) must be 2×2 .*n − m = 2"):
        Gains(K=np.eye(3)).resolve(2, 1, 4, theta0=np.zeros(4), M=np.ones(4))
    with pytest.raises(GainError, match=r"Lambda_f .* must be 1×1"):
        Gains(Lambda_f=np.eye(2)).resolve(2, 1, 4, theta0=np.zeros(4), M=np.ones(4))
    with pytest.raises(GainError, match=r"Gamma .* must be 4×4"):
        Gains(Gamma=np.ones(3)).resolve(2, 1, 4, theta0=np.zeros(4), M=np.ones(4))
    with pytest.raises(GainError, match="r = 4"):
        Gains(theta0=np.zeros(3)).resolve(2, 1, 4, M=np.ones(4))
    with pytest.raises(GainError, match="diagonal"):
        Gains(Gamma=[[1.0, 0.1], [0.1, 1.0]]).resolve(
            1, 1, 2, theta0=np.zeros(2), M=np.ones(2), diagonal_gamma=True
        )
    with pytest.raises(GainError, match="not set"):
        Gains().resolve(1, 1, 2)


def test_from_dict_lists_the_valid_keys():
    g = Gains.from_dict(
        {"Lambda_m": 10, "gamma": 2, "rho4": 5, "kf": 20, "k_bar": 15, "d3_bar": 95, "Q": 1.0}
    )
    assert g.k_bar == 15 and g.d3_bar == 95
    with pytest.raises(GainError, match=r"unknown gain.*'Lambda_f'"):
        Gains.from_dict({"Lambda": 10})
    assert Gains.from_dict(g) is g
    assert Gains.from_dict(g.to_dict()).to_dict() == g.to_dict()


def test_given_sizes_are_read_by_the_roles_the_fields_declare():
    """A vector or matrix fixes its role's size (K and Kd: n − m, Λf: m, M: r, Q: e); a
    scalar s·I fixes none."""
    g = Gains(K=[1.0, 2.0], Kd=np.eye(2), Lambda_f=3.0, M=[1.0, 1.0, 1.0], Q=np.eye(6))
    assert g.given_sizes() == {"n1": 2, "r": 3, "e": 6}
    assert Gains().given_sizes() == {}
    assert Gains.size_roles()["K"] == "n1" and Gains.size_roles()["Lambda_f"] == "m"
