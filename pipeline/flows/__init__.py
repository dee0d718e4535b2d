"""Prefect flows: thin compositions of the stages; the only place that imports prefect."""

from pipeline.flows.logs import attach_pipeline_logs

attach_pipeline_logs()
