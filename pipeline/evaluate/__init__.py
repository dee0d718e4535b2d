"""Evaluation of denoisers on test and held-out items: metrics, noise floors, timing, stability
verdicts, model size, HTML/JSON reports and their nightly history. ``stage.evaluate_store`` scores;
``stage.prepare_and_evaluate`` also makes its inputs (held-out items, sweep models). Import the
modules themselves: this package imports nothing, so a light one (``catalog``, ``heldout``) stays
light for ``mcdp validate``."""
