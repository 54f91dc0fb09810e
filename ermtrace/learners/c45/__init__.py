"""C4.5 Release 8 exactly as Weka's J48, with an exact fast leave-one-out.

``C45Classifier`` is the estimator; ``tree`` grows/collapses/prunes, ``split`` scores
candidate tests, ``render`` prints J48's text format, ``loo`` is the leave-one-out.
"""

from __future__ import annotations

from ermtrace.learners.c45.estimator import C45Classifier

__all__ = ["C45Classifier"]
