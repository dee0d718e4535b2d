"""Report test data: the evaluation's synthetic test items, scored by the evaluation."""
from tests.evaluate.conftest import items  # noqa: F401  (the fixture, shared)
