"""Which failures are the user's to fix and how they read: one line for input errors and
unwritable targets, None (keep the traceback) for anything else."""
import errno

from pipeline.core.errors import input_error_line
from pipeline.scenes.errors import SceneError
from pipeline.store import StoreError
from pipeline.train.checkpoint import CheckpointError
from schemas.io import SpecError


def test_input_errors_read_in_one_line_and_bugs_keep_their_traceback():
    assert input_error_line(SceneError("scene x:\n\tError in 'usd' : bad")) == "scene x: Error in 'usd' : bad"
    assert input_error_line(StoreError("store s is busy")) == "store s is busy"
    assert input_error_line(CheckpointError("m.pt: altered")) == "m.pt: altered"
    assert input_error_line(SpecError("a.yaml: x: bad\na.yaml: y: bad")) == "a.yaml: x: bad\na.yaml: y: bad"
    denied = PermissionError(errno.EACCES, "Permission denied", "/srv/out")
    assert input_error_line(denied).startswith("cannot write or read /srv/out: Permission denied; give a location")
    assert input_error_line(OSError(errno.EROFS, "Read-only file system", "/ro")).startswith("cannot write or read /ro")
    assert input_error_line(OSError(errno.EIO, "Input/output error", "/d")) is None
    assert input_error_line(ValueError("a bug")) is None and input_error_line(KeyError("k")) is None
