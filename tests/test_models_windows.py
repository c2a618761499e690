"""Window scores equal scoring each window as its own clip; batched ensemble scoring equals one by one."""
from __future__ import annotations

import numpy as np
import pytest

from naturalness_addon.models import (SLDS, GaussianHMM, MixtureOfGaussians, ModelInputError, NaiveBayes,
                                      frame_log_likelihood_many, score_windows_many)


def _data(seed=0, n=4, t=160, d=3):
    rng = np.random.default_rng(seed)
    return [np.cumsum(rng.normal(size=(t, d)), axis=0) * 0.1 for _ in range(n)]


@pytest.fixture(scope="module")
def fitted():
    train = _data()
    return {
        "naive_bayes": NaiveBayes(n_buckets=30).fit(train),
        "mog": MixtureOfGaussians(n_components=4, n_iter=10).fit(train),
        "hmm": GaussianHMM(n_components=5, n_iter=5).fit(train),
        "slds": SLDS(n_components=3, n_iter=5).fit(train),
    }


@pytest.mark.parametrize("kind", ["naive_bayes", "mog", "hmm", "slds"])
@pytest.mark.parametrize("length,step", [(20, 7), (3, 1), (97, 97), (120, 1)])
def test_windows_equal_separate_scores(fitted, kind, length, step):
    model = fitted[kind]
    X = _data(seed=5, n=1, t=120)[0]
    windows = model.score_windows(X, length, step)
    starts = range(0, len(X) - length + 1, step)
    expected = [model.score(X[s:s + length]) for s in starts]
    assert windows.shape == (len(expected),)
    np.testing.assert_allclose(windows, expected, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("kind", ["naive_bayes", "mog", "hmm", "slds"])
def test_frame_terms_sum_to_score(fitted, kind):
    model = fitted[kind]
    X = _data(seed=6, n=1, t=50)[0]
    ll = model.frame_log_likelihood(X)
    assert ll.shape == (50,)
    assert model.score(X) == pytest.approx(ll.sum() / 50, rel=1e-12)
    # Frame t's term depends only on frames up to t: the prefix's terms are the same.
    np.testing.assert_allclose(model.frame_log_likelihood(X[:20]), ll[:20], rtol=1e-10, atol=1e-12)


def test_window_arguments_are_checked(fitted):
    X = _data(n=1, t=30)[0]
    with pytest.raises(ModelInputError, match="window length between 3 and the clip's 30 frames, found 2"):
        fitted["slds"].score_windows(X, 2, 1)
    with pytest.raises(ModelInputError, match="found 31"):
        fitted["hmm"].score_windows(X, 31, 1)
    with pytest.raises(ModelInputError, match="step >= 1, found 0"):
        fitted["hmm"].score_windows(X, 10, 0)


def test_batched_scoring_equals_one_by_one():
    train = _data(seed=2)
    models = [GaussianHMM(n_components=4, n_iter=3, random_state=i).fit([s[:, :i + 1] for s in train])
              for i in range(3)]
    models += [SLDS(n_components=4, n_iter=3).fit(train), SLDS(n_components=4, n_iter=2, diagonal=True).fit(train),
               NaiveBayes().fit(train), GaussianHMM(n_components=6, n_iter=3).fit(train)]
    X = _data(seed=9, n=1, t=90)[0]
    inputs = [X[:, :i + 1] for i in range(3)] + [X] * 4
    for got, model, x in zip(frame_log_likelihood_many(models, inputs), models, inputs):
        np.testing.assert_allclose(got, model.frame_log_likelihood(x), rtol=1e-12)
    for got, model, x in zip(score_windows_many(models, inputs, 30, 10), models, inputs):
        np.testing.assert_allclose(got, model.score_windows(x, 30, 10), rtol=1e-12)
