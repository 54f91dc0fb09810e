"""A C-SVC that calls scikit-learn's libsvm binding directly, for the many tiny fits.

``PaperSVM`` trains a C-SVC six times or more per fit (the full model and one per fold
of every class pair's Platt cross-validation), and ERM fits it on every GLOO fold of
every pair. On its learning sets of a few dozen rows, ``sklearn.svm.SVC`` spends about
four fifths of each ``fit`` and ``decision_function`` validating its input (dtype and
finiteness checks, dataframe detection, target checks), not in libsvm.
:class:`CSVC` makes the same two calls into ``sklearn.svm._libsvm`` that
``SVC(kernel=..., decision_function_shape="ovo")`` makes on a dense float64 array,
with the same arguments, so the model and its decision values are those of ``SVC``
bit for bit (``tests/learners/test_svm_libsvm.py`` compares them on many problems,
so a scikit-learn release that changes the binding fails the suite, not the
results). It even draws libsvm's unused seed from numpy's global generator as
``SVC(random_state=None)`` does, so that generator's state is unchanged too.

Unlike ``SVC``, whose default ``max_iter=-1`` lets the solver run without end, it
bounds libsvm's SMO at libsvm's own limit, max(10^7, 100 l) iterations for l rows
(the reference ``svm.cpp``'s; scikit-learn's copy replaced it by ``max_iter``). Some
cubic-kernel problems at C = 100 make the unbounded solver cycle for ever (one fit of
243 rows of the 12x 4B8R ran over 45 minutes without finishing; scikit-learn issues
#13557 and #30353 report the same); a fit that converges within the bound is the same
bit for bit either way, and one that reaches it warns, as libsvm does.

Inputs are trusted: C-ordered float64 rows without missing values, and labels of at
least two classes (``PaperSVM`` guarantees both).
"""

from __future__ import annotations

import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.svm import _libsvm
from sklearn.utils import check_random_state

#: libsvm's svm_type for C-SVC (``sklearn.svm._base.LIBSVM_IMPL.index("c_svc")``).
_C_SVC = 0
_SEED_RANGE = np.iinfo("i").max
_NO_WEIGHTS = np.empty(0, dtype=np.float64)
#: libsvm's iteration limit: ``max(10000000, l > INT_MAX / 100 ? INT_MAX : 100 * l)``.
_LIBSVM_MIN_ITER = 10_000_000
_INT_MAX = np.iinfo(np.int32).max


def libsvm_max_iter(n_rows: int) -> int:
    """The reference libsvm's bound on SMO iterations for ``n_rows`` training rows."""
    return max(_LIBSVM_MIN_ITER, _INT_MAX if n_rows > _INT_MAX // 100 else 100 * n_rows)


_libsvm.set_verbosity_wrap(0)


class CSVC:
    """libsvm C-SVC: ``fit`` and ``decision_function`` as ``SVC``'s, without validation.

    The fitted attributes scikit-learn's ``SVC`` exposes and ``PaperSVM`` reads:
    ``classes_``, ``support_``, ``support_vectors_``, ``n_support_``, and
    ``dual_coef_`` and ``intercept_`` with ``SVC``'s sign for two classes, and
    ``n_iter_``, libsvm's iterations per class pair.
    ``max_iter`` None is libsvm's bound (:func:`libsvm_max_iter`), -1 no bound.
    """

    def __init__(
        self,
        C: float,
        kernel: str,
        degree: int,
        gamma: float,
        coef0: float,
        tol: float,
        shrinking: bool,
        cache_size: float,
        max_iter: int | None = None,
    ) -> None:
        self.C = C
        self.kernel = kernel
        self.degree = degree
        self.gamma = gamma
        self.coef0 = coef0
        self.tol = tol
        self.shrinking = shrinking
        self.cache_size = cache_size
        self.max_iter = max_iter

    def fit(self, X: np.ndarray, y: np.ndarray) -> CSVC:
        """Train on rows ``X`` and labels ``y`` (any sortable values, two classes or more)."""
        X = np.ascontiguousarray(X, dtype=np.float64)
        classes, codes = np.unique(y, return_inverse=True)
        self.classes_ = classes
        seed = check_random_state(None).randint(_SEED_RANGE)
        max_iter = libsvm_max_iter(len(X)) if self.max_iter is None else int(self.max_iter)
        (
            self.support_,
            self.support_vectors_,
            self.n_support_,
            dual_coef,
            intercept,
            self._prob_a,
            self._prob_b,
            fit_status,
            self.n_iter_,
        ) = _libsvm.fit(
            X,
            np.asarray(codes.ravel(), dtype=np.float64, order="C"),
            svm_type=_C_SVC,
            sample_weight=_NO_WEIGHTS,
            class_weight=np.ones(len(classes), dtype=np.float64),
            kernel=self.kernel,
            C=float(self.C),
            nu=0.0,
            probability=False,
            degree=int(self.degree),
            shrinking=bool(self.shrinking),
            tol=float(self.tol),
            cache_size=float(self.cache_size),
            coef0=float(self.coef0),
            gamma=float(self.gamma),
            epsilon=0.0,
            max_iter=max_iter,
            random_seed=seed,
        )
        if fit_status == 1:  # the bound reached before the tolerance, as SVC warns
            warnings.warn(
                f"libsvm stopped at its bound of {max_iter} iterations on {len(X)} rows "
                f"before reaching tol={self.tol}",
                ConvergenceWarning,
                stacklevel=2,
            )
        if not (np.isfinite(intercept).all() and np.isfinite(dual_coef).all()):
            raise ValueError("the SVM's dual coefficients or intercepts are not finite")
        self._dual_coef = dual_coef
        self._intercept = intercept
        binary = len(classes) == 2
        self.dual_coef_ = -dual_coef if binary else dual_coef
        self.intercept_ = -intercept if binary else intercept.copy()
        return self

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """One-vs-one decision values, ``SVC``'s: for two classes a 1-d array whose
        positive sign favours ``classes_[1]``, else (n, n_pairs)."""
        dec = _libsvm.decision_function(
            np.ascontiguousarray(X, dtype=np.float64),
            self.support_,
            self.support_vectors_,
            self.n_support_,
            self._dual_coef,
            self._intercept,
            self._prob_a,
            self._prob_b,
            svm_type=_C_SVC,
            kernel=self.kernel,
            degree=int(self.degree),
            cache_size=float(self.cache_size),
            coef0=float(self.coef0),
            gamma=float(self.gamma),
        )
        if len(self.classes_) == 2:
            return -dec.ravel()
        return dec
