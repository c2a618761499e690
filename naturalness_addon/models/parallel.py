"""Fit many estimators at once (an ensemble's 26 models) on all cores, each job with single-threaded BLAS.

One model per job: the models are independent, and one BLAS thread per job avoids oversubscribing the
cores (numpy's BLAS would otherwise start a thread per core inside every job).
"""
from __future__ import annotations

from typing import Callable, Sequence

from .base import ModelInputError, SequenceModel


def _fit_one(estimator: SequenceModel, sequences) -> SequenceModel:
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return estimator.fit(sequences)


def fit_many(estimators: Sequence[SequenceModel], datasets: Sequence, n_jobs: int = -1,
             progress: Callable[[int, int], None] | None = None) -> list[SequenceModel]:
    """Fit ``estimators[i]`` on ``datasets[i]`` (a list of (T, D) arrays each); returns the fitted models
    in order. ``progress(done, total)`` is called as models finish (in the calling process)."""
    from joblib import Parallel, delayed

    if len(estimators) != len(datasets):
        raise ModelInputError(f"fit_many: expected one dataset per estimator ({len(estimators)}), found "
                              f"{len(datasets)}")
    total = len(estimators)
    if progress is not None:
        progress(0, total)
    if total == 0:
        return []
    # Largest jobs first so that the last job to finish is a short one.
    order = sorted(range(total), key=lambda i: -sum(len(s) for s in datasets[i]) * getattr(
        estimators[i], "n_components", 1) ** 2)
    results: list = [None] * total
    parallel = Parallel(n_jobs=n_jobs, return_as="generator_unordered")
    jobs = parallel(delayed(lambda i: (i, _fit_one(estimators[i], datasets[i])))(i) for i in order)
    for done, (i, model) in enumerate(jobs, start=1):
        results[i] = model
        if progress is not None:
            progress(done, total)
    return results
