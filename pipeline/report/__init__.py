"""The evaluation report made readable: ``page`` (the self-contained HTML page and the JSON),
``charts``, ``crops``, ``summary`` (headline, markdown), ``history`` (the nightly index) and
``results_page`` (docs/results.md). Depends only on the report schema (``schemas.report``), the
image strips handed to it and ``pipeline.score``'s error definitions."""
