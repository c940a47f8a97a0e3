"""Estimation: observers run on measurements (:class:`~modelgen.estimation.observer.Observer`),
the estimates they return, the automatic gain design, the preprocessing from sensor channels to
the observers' measurement, and the baseline estimators (inertial profiler, Kalman filters)."""
