"""INFANTE's navigation: the state estimator (pure core, :mod:`infante_nav.ekf`) and its node."""
