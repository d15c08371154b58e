"""Another checkout's `ganav_core` (a git worktree of an earlier commit) imported beside this one, so a
benchmark can time today's code and the earlier code interleaved in one process."""
from __future__ import annotations

import contextlib
import importlib
import importlib.util
import sys
from pathlib import Path

from ..errors import GanavError

ALIAS = "ganav_core_baseline"


def baseline_module(repo: str | Path, module: str):
    """`ganav_core.<module>` of the checkout at `repo`, imported as `ganav_core_baseline.<module>`
    (the package uses relative imports, so its modules resolve within that copy)."""
    package_dir = Path(repo) / "ganav_core"
    if not (package_dir / "__init__.py").is_file():
        raise GanavError(f"--baseline {repo}: no ganav_core package there (give a checkout's root, "
                         "e.g. `git worktree add /tmp/base HEAD`)")
    loaded = sys.modules.get(ALIAS)
    if loaded is None:
        spec = importlib.util.spec_from_file_location(ALIAS, package_dir / "__init__.py",
                                                      submodule_search_locations=[str(package_dir)])
        loaded = importlib.util.module_from_spec(spec)
        sys.modules[ALIAS] = loaded
        spec.loader.exec_module(loaded)
    elif Path(loaded.__file__).resolve().parent != package_dir.resolve():
        raise GanavError(f"--baseline {repo}: another baseline ({Path(loaded.__file__).parent}) is loaded already")
    return importlib.import_module(f"{ALIAS}.{module}")


SPIN_KEYS = ("session.intra_op.allow_spinning", "session.inter_op.allow_spinning")


@contextlib.contextmanager
def sessions_that_sleep():
    """onnxruntime sessions made inside (an earlier checkout's too) put idle threads to sleep, as this
    checkout's do: where one process interleaves sessions, a spinning one's threads busy-wait on the
    cores the next one runs on, so before and after would measure each other instead of their code."""
    import onnxruntime as ort

    original = ort.InferenceSession.__init__

    def init(self, path_or_bytes, sess_options=None, *args, **kwargs):
        options = sess_options if sess_options is not None else ort.SessionOptions()
        for key in SPIN_KEYS:
            try:
                options.get_session_config_entry(key)
            except RuntimeError:  # not set: the earlier code's sessions
                options.add_session_config_entry(key, "0")
        original(self, path_or_bytes, options, *args, **kwargs)

    ort.InferenceSession.__init__ = init
    try:
        yield
    finally:
        ort.InferenceSession.__init__ = original
