# Two commands set up and run everything on a fresh machine: `make demo` and `make test`.
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: bootstrap demo test schemas results bench clean

bootstrap:
	@bash scripts/bootstrap.sh

demo: bootstrap
	$(VENV)/bin/mcdp run configs/quickstart.yaml

test: bootstrap
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -q

schemas: bootstrap
	$(PY) -m schemas.export

results: bootstrap  # docs/results.md from the JSONs kept in docs/results/ (and nothing else)
	$(VENV)/bin/mcdp study results

bench: bootstrap
	$(PY) benchmarks/render_throughput.py --quick

clean:
	rm -rf runs .pytest_cache
