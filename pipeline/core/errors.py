"""Which failures are the user's to fix, and their one line: a spec, store, scene or checkpoint
that cannot be used (each stage's error type says what and how to fix it) and a target that
cannot be written (read-only, protected, full). Entry points (`mcdp`, ``python -m
pipeline.dataset``) print that line and exit 2 instead of a traceback; anything else is a bug
and keeps its traceback. The error types are looked up among the modules already imported (a
type whose module is not loaded cannot have been raised), so nothing is imported here."""
from __future__ import annotations

import errno
import sys

#: Module -> error type raised there for input the user must fix.
INPUT_ERRORS = {"schemas.io": "SpecError", "pipeline.store.layout": "StoreError",
                "pipeline.scenes.errors": "SceneError", "pipeline.train.checkpoint": "CheckpointError",
                "pipeline.oidn.checkpoint": "OIDNCheckpointError", "pipeline.oidn.tza": "TZAError",
                "pipeline.oidn.engine": "OIDNModelError"}
#: errno values of a write that the location refuses.
UNWRITABLE = {errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOSPC, errno.EDQUOT}


def input_error_types() -> tuple[type[BaseException], ...]:
    """The ``INPUT_ERRORS`` types of the modules imported so far."""
    return tuple(getattr(sys.modules[m], name) for m, name in INPUT_ERRORS.items() if m in sys.modules)


def input_error_line(exc: BaseException) -> str | None:
    """The message of a failure the user must fix (see the module doc), None for any other. It
    is one line (a spec's, one line per bad field)."""
    if isinstance(exc, input_error_types()):
        text = str(exc).strip()
        return text if type(exc).__name__ == "SpecError" else " ".join(text.split())
    if isinstance(exc, OSError) and exc.errno in UNWRITABLE:
        where = exc.filename if exc.filename is not None else "the output"
        return (f"cannot write or read {where}: {exc.strerror or exc}; give a location this user can write "
                "(work_dir in the config, or the command's output option)")
    return None
