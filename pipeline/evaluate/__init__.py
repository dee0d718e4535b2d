"""Evaluation of denoisers on test and held-out items, producing the report data: the method
catalog (``names``: the registry; ``catalog`` builds it; adapters ``methods``, ``oidn``,
``models``) and the suites: the main evaluation (``run``), stability (``stress``, ``stability``,
``identical``), timing (``timing``, ``host``), the model-size sweep (``sweep``, ``selection``),
held-out scenes (``heldout_spaces``, ``heldout``) and the studies (``study``).
``stage.evaluate_store`` runs them and writes the report (``pipeline.report``). Import the
modules themselves: this package imports nothing, so a light one (``names``, ``heldout_spaces``)
stays light for ``mcdp validate``."""
