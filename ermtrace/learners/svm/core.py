"""The SVM's arithmetic on arrays, without scikit-learn: Orange 2's preprocessing and
libsvm's ``-b 1`` probability procedure (Platt sigmoids, pairwise coupling).

:class:`Expansion` is Orange's SVMLearner preprocessing ([0, 1] scaling of continuous
columns by the training min and max, nominal 0/1 columns); :func:`sigmoid_train`,
:func:`sigmoid_predict` and :func:`multiclass_probability` are libsvm's probability
functions as docs/learners.md describes them. ``ermtrace/learners/svm/estimator.py``
(``PaperSVM``) trains libsvm and calls these.
"""

from __future__ import annotations

import math

import numpy as np

from ermtrace.learners._tabular import Schema, refuse_missing
from ermtrace.learners.encoded import EncodedData

#: libsvm clips pairwise probabilities into [MIN_PROB, 1 - MIN_PROB].
MIN_PROB = 1e-7


def sigmoid_train(dec: np.ndarray, labels: np.ndarray) -> tuple[float, float]:
    """Platt's sigmoid P(+1 | f) = 1 / (1 + exp(A f + B)), fitted as libsvm does.

    ``labels`` > 0 mark the positive class. Newton's method with backtracking line
    search on the regularised targets (N+ + 1) / (N+ + 2) and 1 / (N- + 2).
    """
    dec = np.asarray(dec, dtype=np.float64)
    pos = np.asarray(labels) > 0
    prior1 = float(pos.sum())
    prior0 = float(len(pos) - prior1)
    max_iter, min_step, sigma, eps = 100, 1e-10, 1e-12, 1e-5
    t = np.where(pos, (prior1 + 1.0) / (prior1 + 2.0), 1.0 / (prior0 + 2.0))

    def objective(a: float, b: float) -> float:
        f = dec * a + b
        return float(
            np.sum(
                np.where(
                    f >= 0,
                    t * f + np.log1p(np.exp(-np.abs(f))),
                    (t - 1) * f + np.log1p(np.exp(-np.abs(f))),
                )
            )
        )

    a, b = 0.0, math.log((prior0 + 1.0) / (prior1 + 1.0))
    fval = objective(a, b)
    for _ in range(max_iter):
        f = dec * a + b
        e = np.exp(-np.abs(f))
        p = np.where(f >= 0, e / (1.0 + e), 1.0 / (1.0 + e))
        q = 1.0 - p
        d2 = p * q
        h11 = sigma + float(np.sum(dec * dec * d2))
        h22 = sigma + float(np.sum(d2))
        h21 = float(np.sum(dec * d2))
        d1 = t - p
        g1 = float(np.sum(dec * d1))
        g2 = float(np.sum(d1))
        if abs(g1) < eps and abs(g2) < eps:
            break
        det = h11 * h22 - h21 * h21
        da = -(h22 * g1 - h21 * g2) / det
        db = -(-h21 * g1 + h11 * g2) / det
        gd = g1 * da + g2 * db
        step = 1.0
        while step >= min_step:
            new_a, new_b = a + step * da, b + step * db
            new_f = objective(new_a, new_b)
            if new_f < fval + 0.0001 * step * gd:
                a, b, fval = new_a, new_b, new_f
                break
            step /= 2.0
        if step < min_step:
            break
    return a, b


def sigmoid_predict(dec: np.ndarray, a: float | np.ndarray, b: float | np.ndarray) -> np.ndarray:
    """P(+1 | f) under the fitted sigmoid, computed without overflow (``a``, ``b``: one
    sigmoid, or one per column of ``dec``)."""
    f = np.asarray(dec, dtype=np.float64) * a + b
    e = np.exp(-np.abs(f))
    return np.where(f >= 0, e / (1.0 + e), 1.0 / (1.0 + e))


def multiclass_probability(r: np.ndarray) -> np.ndarray:
    """libsvm's pairwise coupling (Wu, Lin & Weng 2004, method 2) of r[i, j] = P(i | i or j)."""
    k = r.shape[0]
    q = np.zeros((k, k))
    for t in range(k):
        for j in range(k):
            if j != t:
                q[t, t] += r[j, t] * r[j, t]
                q[t, j] = -r[j, t] * r[t, j]
    p = np.full(k, 1.0 / k)
    eps = 0.005 / k
    for _ in range(max(100, k)):
        qp = q @ p
        pqp = float(p @ qp)
        if np.max(np.abs(qp - pqp)) < eps:
            break
        for t in range(k):
            diff = (-qp[t] + pqp) / q[t, t]
            p[t] += diff
            pqp = (pqp + diff * (diff * q[t, t] + 2 * qp[t])) / (1 + diff) / (1 + diff)
            qp = (qp + diff * q[t]) / (1 + diff)
            p /= 1 + diff
    return p


class Expansion:
    """Orange's SVM preprocessing: [0, 1] scaling and nominal 0/1 columns."""

    def __init__(self, schema: Schema, enc: EncodedData) -> None:
        refuse_missing("the paper's SVM (svm)", enc, schema)
        self.schema = schema
        cont = enc.continuous
        self.low = cont.min(axis=0) if cont.shape[1] else np.zeros(0)
        span = (cont.max(axis=0) - self.low) if cont.shape[1] else np.zeros(0)
        self.span = np.where(span == 0, 1.0, span)
        self.widths = [
            len(schema.columns[i].values) if len(schema.columns[i].values) > 2 else 1
            for i in schema.nominal
        ]
        self.n_columns = cont.shape[1] + sum(self.widths)

    def transform(self, enc: EncodedData) -> np.ndarray:
        """The SVM's input columns for encoded rows (anything with ``continuous`` and
        ``nominal`` arrays on this schema). Missing values are refused: libsvm has no
        way to take them."""
        refuse_missing("the paper's SVM (svm)", enc, self.schema)
        parts = [(enc.continuous - self.low) / self.span]
        for j, width in enumerate(self.widths):
            codes = enc.nominal[:, j]
            if width == 1:
                # binary: 0 / 1 by value index; a value outside the list sits halfway
                parts.append(np.where(codes < 0, 0.5, codes.astype(np.float64))[:, None])
            else:
                block = np.zeros((len(codes), width))
                seen = codes >= 0
                block[np.flatnonzero(seen), codes[seen]] = 1.0
                parts.append(block)
        return np.ascontiguousarray(np.hstack(parts))
