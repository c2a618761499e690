"""Models as plain arrays: exact round trips, and clear errors for junk."""
from __future__ import annotations

import io

import numpy as np
import pytest

from naturalness_addon.models import (MODEL_KINDS, SLDS, GaussianHMM, MixtureOfGaussians, ModelFormatError,
                                      NaiveBayes, NotFittedModelError, load_model)


@pytest.fixture(scope="module")
def fitted():
    rng = np.random.default_rng(0)
    train = [np.cumsum(rng.normal(size=(120, 3)), axis=0) * 0.1 for _ in range(3)]
    return [NaiveBayes(n_buckets=20).fit(train), MixtureOfGaussians(n_components=3, n_iter=5).fit(train),
            GaussianHMM(n_components=4, n_iter=3).fit(train), SLDS(n_components=2, n_iter=3).fit(train),
            SLDS(n_components=2, n_iter=3, diagonal=True).fit(train)], train[0]


def _npz_round_trip(arrays):
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def test_round_trip_is_exact(fitted):
    models, X = fitted
    for model in models:
        arrays = model.to_arrays()
        assert all(isinstance(v, np.ndarray) and v.dtype != object for v in arrays.values())
        again = load_model(_npz_round_trip(arrays))
        assert type(again) is type(model)
        again_arrays = again.to_arrays()
        assert sorted(again_arrays) == sorted(arrays)
        for name in arrays:
            np.testing.assert_array_equal(again_arrays[name], arrays[name], err_msg=name)
        np.testing.assert_array_equal(again.frame_log_likelihood(X), model.frame_log_likelihood(X))
        assert again.n_parameters == model.n_parameters


def test_kinds_are_registered():
    assert sorted(MODEL_KINDS) == ["flight_gravity", "hmm", "mog", "naive_bayes", "range_of_motion", "slds",
                                 "window_gaussian"]


def _broken(arrays, name, value):
    out = dict(arrays)
    out[name] = value
    return out


def test_rejects_wrong_shapes_nan_kind_objects(fitted):
    models, _ = fitted
    hmm = models[2].to_arrays()
    with pytest.raises(ModelFormatError, match=r"'transmat' of shape \(4, 4\), found \(4, 3\)"):
        load_model(_broken(hmm, "transmat", hmm["transmat"][:, :3]))
    with pytest.raises(ModelFormatError, match="finite values in 'means'"):
        load_model(_broken(hmm, "means", np.full_like(hmm["means"], np.nan)))
    with pytest.raises(ModelFormatError, match="numeric array, found dtype object"):
        load_model(_broken(hmm, "variances", hmm["variances"].astype(object)))
    with pytest.raises(ModelFormatError, match="positive values in 'variances'"):
        load_model(_broken(hmm, "variances", -hmm["variances"]))
    with pytest.raises(ModelFormatError, match="'startprob' to sum to 1"):
        load_model(_broken(hmm, "startprob", hmm["startprob"] * 2))
    with pytest.raises(ModelFormatError, match="kind among .* found 'pickle'"):
        load_model(_broken(hmm, "kind", np.array("pickle")))
    with pytest.raises(ModelFormatError, match="kind 'slds', found kind 'hmm'"):
        SLDS.from_arrays(hmm)
    with pytest.raises(ModelFormatError, match="schema_version 1 .* found 99"):
        load_model(_broken(hmm, "schema_version", np.array(99)))
    with pytest.raises(ModelFormatError, match="'kind' to be a scalar unicode"):
        load_model(_broken(hmm, "kind", np.array([1, 2])))
    without = dict(hmm)
    del without["means"]
    with pytest.raises(ModelFormatError, match="array named 'means'"):
        load_model(without)
    with pytest.raises(ModelFormatError, match="'kind' array"):
        load_model({"means": hmm["means"]})
    slds = models[3].to_arrays()
    with pytest.raises(ModelFormatError, match=r"\(K, 2D\+1, D\)"):
        load_model(_broken(slds, "coefficients", slds["coefficients"][:, :-1]))
    nb = models[0].to_arrays()
    with pytest.raises(ModelFormatError, match="'upper' > 'lower'"):
        load_model(_broken(nb, "upper", nb["lower"]))


def test_unfitted_models_say_so():
    with pytest.raises(NotFittedModelError, match="fitted model"):
        GaussianHMM().to_arrays()
    with pytest.raises(NotFittedModelError, match="fitted model"):
        SLDS().score(np.zeros((5, 2)))
