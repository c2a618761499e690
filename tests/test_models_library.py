"""NumPy scoring and EM against the libraries' own results (scikit-learn, hmmlearn), on real CMU angles."""
from __future__ import annotations

import numpy as np
import pytest

from naturalness_addon.models import SLDS, GaussianHMM, MixtureOfGaussians
from naturalness_addon.models.forward import TimeMajorLayout, forward_backward
from naturalness_addon.models.slds import lift

from .conftest import load_trial

RTOL = 1e-6


def cmu_angles(trial: str, bones=("rfemur", "rtibia", "lfemur", "ltibia", "lowerback")) -> np.ndarray:
    """Real-ish features: some joint angles of a CMU clip in radians at 30 Hz, with their velocities."""
    _, motion = load_trial(trial)
    angles = np.radians(np.concatenate([motion.channels[b] for b in bones], axis=1))[::4]
    velocity = np.gradient(angles, axis=0) * 30.0
    return np.concatenate([angles, 0.1 * velocity], axis=1)


@pytest.fixture(scope="module")
def walk(cmu_dir):
    train = [cmu_angles("02_01"), cmu_angles("02_02")]
    held_out = cmu_angles("05_01")
    return train, held_out


def test_mixture_matches_sklearn_score_samples(walk):
    train, test = walk
    model = MixtureOfGaussians(n_components=12, n_iter=20).fit(train)
    ours = model.frame_log_likelihood(test)
    theirs = model.to_sklearn().score_samples(test)
    np.testing.assert_allclose(ours, theirs, rtol=RTOL)
    assert model.score(test) == pytest.approx(float(np.mean(theirs)), rel=RTOL)


def test_hmm_matches_hmmlearn_score_and_per_frame(walk):
    train, test = walk
    model = GaussianHMM(n_components=8, n_iter=10).fit(train)
    reference = model.to_hmmlearn()
    ours = model.frame_log_likelihood(test)
    assert ours.sum() == pytest.approx(reference.score(test), rel=RTOL)
    # Per-frame terms: differences of hmmlearn's scores of growing prefixes.
    prefix = np.array([reference.score(test[:t]) for t in range(1, 41)])
    np.testing.assert_allclose(ours[:40], np.diff(prefix, prepend=0.0), rtol=RTOL, atol=1e-9)


def test_slds_matches_hmmlearn_based_forward(walk):
    train, test = walk
    for diagonal in (False, True):
        model = SLDS(n_components=3, n_iter=5, diagonal=diagonal).fit(train)
        ours = model.frame_log_likelihood(test)
        assert ours.sum() == pytest.approx(model.to_hmmlearn().score(lift(test)), rel=RTOL)
        # The first frame alone is the pair mixture's marginal: check it against a brute-force sum.
        d = test.shape[1]
        x = test[0]
        means, var = model.init_means_[:, :d], model.init_variances_[:, :d]
        comp = -0.5 * (np.log(2 * np.pi * var) + (x - means) ** 2 / var).sum(axis=1)
        assert ours[0] == pytest.approx(np.log(np.sum(model.startprob_ * np.exp(comp))), rel=RTOL)


def test_forward_backward_matches_hmmlearn_lattices():
    from hmmlearn import _hmmc

    rng = np.random.default_rng(1)
    k, lengths = 4, np.array([5, 9, 1, 7, 9, 2])
    log_emission = rng.normal(size=(lengths.sum(), k)) * 30.0   # wide range: exercises the scaling
    startprob, transmat = rng.dirichlet(np.ones(k)), rng.dirichlet(np.ones(k), size=k)
    layout = TimeMajorLayout(lengths)
    ours = forward_backward(startprob, transmat, log_emission[layout.order], layout)
    total, gammas, trans = 0.0, [], np.zeros((k, k))
    for e in np.split(log_emission, np.cumsum(lengths)[:-1]):
        ll, fwd = _hmmc.forward_log(startprob, transmat, e)
        bwd = _hmmc.backward_log(startprob, transmat, e)
        total += ll
        gammas.append(np.exp(fwd + bwd - ll))
        if len(e) > 1:
            trans += np.exp(_hmmc.compute_log_xi_sum(fwd, transmat, bwd, e))
    assert ours.log_likelihood == pytest.approx(total, rel=1e-10)
    np.testing.assert_allclose(layout.to_input_order(ours.gamma), np.concatenate(gammas), atol=1e-10)
    np.testing.assert_allclose(ours.start, sum(g[0] for g in gammas), atol=1e-10)
    np.testing.assert_allclose(ours.trans, trans, atol=1e-10)


def test_hmm_numpy_em_equals_hmmlearn_em(walk):
    train, _ = walk
    fast = GaussianHMM(n_components=6, n_iter=3, tol=0.0, engine="numpy").fit(train)
    slow = GaussianHMM(n_components=6, n_iter=3, tol=0.0, engine="hmmlearn").fit(train)
    np.testing.assert_allclose(fast.monitor_history_, slow.monitor_history_, rtol=1e-9)
    for name in ("startprob_", "transmat_", "means_", "variances_"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=RTOL, atol=1e-10, err_msg=name)


@pytest.mark.parametrize("diagonal", [False, True])
def test_slds_numpy_em_equals_hmmlearn_em(walk, diagonal):
    train, _ = walk
    fast = SLDS(n_components=3, n_iter=3, tol=0.0, diagonal=diagonal, engine="numpy").fit(train)
    slow = SLDS(n_components=3, n_iter=3, tol=0.0, diagonal=diagonal, engine="hmmlearn").fit(train)
    np.testing.assert_allclose(fast.monitor_history_, slow.monitor_history_, rtol=1e-9)
    for name in ("startprob_", "transmat_", "coefficients_", "noise_variances_", "init_means_", "init_variances_"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=RTOL, atol=1e-9, err_msg=name)
