"""Prefect flows: thin compositions of the stages; the only place that imports prefect."""
