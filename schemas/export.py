"""Export the JSON Schema of every public model to schemas/json/ (`make schemas`)."""
from __future__ import annotations

import json
from pathlib import Path

from pydantic import BaseModel

from schemas.report import EvaluationReport
from schemas.run import RunConfig
from schemas.spec import PerturbationSpace

JSON_DIR = Path(__file__).parent / "json"
MODELS: dict[str, type[BaseModel]] = {
    "perturbation_space": PerturbationSpace,
    "run_config": RunConfig,
    "evaluation_report": EvaluationReport,
}


def render_schemas() -> dict[str, str]:
    """File name -> JSON text of each exported schema."""
    return {f"{name}.schema.json": json.dumps(model.model_json_schema(), indent=2, sort_keys=True) + "\n"
            for name, model in MODELS.items()}


def main() -> None:
    JSON_DIR.mkdir(exist_ok=True)
    for fname, text in render_schemas().items():
        (JSON_DIR / fname).write_text(text)
        print(JSON_DIR / fname)


if __name__ == "__main__":
    main()
