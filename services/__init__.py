"""Deployable processes: the `mcdp` CLI (and, later, deployments, workers, web)."""
