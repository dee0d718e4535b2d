"""mc-denoise-pipeline domain code: one package per stage; flows in pipeline.flows."""
