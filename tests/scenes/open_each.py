"""`python -m tests.scenes.open_each ROOT SCENE...`: load each scene confined to ROOT as a space
would, printing one JSON line per scene ({"scene", "ok", "error"}); what the confinement test
runs under strace."""
from __future__ import annotations

import json
import sys

from pipeline.core.threads import configure_openmp


def main(argv: list[str]) -> int:
    configure_openmp()
    from pipeline.scenes.errors import SceneError
    from pipeline.scenes.loading import load_scene

    root, scenes = argv[0], argv[1:]
    for scene in scenes:
        try:
            load_scene(scene, root=root)
            print(json.dumps({"scene": scene, "ok": True, "error": None}), flush=True)
        except SceneError as exc:
            print(json.dumps({"scene": scene, "ok": False, "error": str(exc)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
