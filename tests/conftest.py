"""Shared test fixtures.

* Makes ``archwalk`` importable from a checkout that is not pip-installed.
* ``xvfb_display``: a private X server (Xvfb) for tests that open real windows.
* ``ctx``: an offscreen GL context per test module.
* ``repo_root`` / ``subprocess_env``: to run ``python -m archwalk ...`` in a child process that
  imports this checkout.
"""

from __future__ import annotations

import atexit
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]

try:
    import archwalk  # noqa: F401
except ImportError:
    sys.path.insert(0, str(REPO_ROOT))



@pytest.fixture(scope="module")
def ctx():
    """A fresh offscreen (EGL) GL context per test module, released after it."""
    from archwalk.render.context import create_offscreen_context

    context = create_offscreen_context()
    yield context
    context.release()


@pytest.fixture(autouse=True, scope="module")
def _private_user_dirs(tmp_path_factory):
    """Keep the user's real settings, recent files and scene cache out of the tests, and each
    test module's out of the next (the viewer saves its settings at exit, and a later module's
    viewer would start from them): every module gets config and cache folders of its own.
    Module scope, so that module-scoped fixtures (a viewer, a loaded scene) see them too."""
    base = tmp_path_factory.mktemp("user-dirs")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("ARCHWALK_CONFIG_DIR", str(base / "config"))
        patch.setenv("ARCHWALK_CACHE_DIR", str(base / "cache"))
        yield


# Display numbers tried in turn; high enough to stay clear of a desktop session's :0/:1.
_XVFB_DISPLAYS = range(87, 120)
_XVFB_START_TIMEOUT_S = 10.0


def _die_with_parent() -> None:
    """In the Xvfb child (Linux): get SIGTERM when the test process dies, however it dies (an
    X fatal error calls exit() and skips fixture finalizers)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _start_xvfb(number: int) -> subprocess.Popen | None:
    """Start ``Xvfb :number``; return it once its socket exists, or None if it cannot start."""
    socket = Path(f"/tmp/.X11-unix/X{number}")
    if socket.exists() or Path(f"/tmp/.X{number}-lock").exists():
        return None  # another server owns that number
    proc = subprocess.Popen(
        ["Xvfb", f":{number}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
    )
    deadline = time.monotonic() + _XVFB_START_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return None  # exited: the number was taken after all
        if socket.exists():
            return proc
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    return None


@pytest.fixture(scope="session")
def xvfb_display():
    """The DISPLAY string (e.g. ``":87"``) of an Xvfb server, 1280x800x24, kept for the session.

    Skips only when the Xvfb binary is absent; failing to start it on every display number tried
    is a test error, not a skip."""
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb) - window tests need it")
    for number in _XVFB_DISPLAYS:
        proc = _start_xvfb(number)
        if proc is not None:
            break
    else:
        raise RuntimeError(f"could not start Xvfb on any display :{_XVFB_DISPLAYS.start}.."
                           f":{_XVFB_DISPLAYS.stop - 1}")
    atexit.register(_stop, proc)  # also on exit() paths that skip the finalizer
    try:
        yield f":{number}"
    finally:
        _stop(proc)
        atexit.unregister(_stop)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The checkout's root folder (holds ``archwalk/``, ``assets/``, ``tests/``)."""
    return REPO_ROOT


@pytest.fixture
def subprocess_env(tmp_path) -> dict:
    """An environment for ``subprocess.run([sys.executable, "-m", "archwalk", ...])``: imports
    this checkout, keeps the user's settings and cache out of the way (ARCHWALK_CONFIG_DIR,
    ARCHWALK_CACHE_DIR in ``tmp_path``), and has no DISPLAY unless the test sets one."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO_ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    env.pop("ARCHWALK_DEBUG", None)
    env["ARCHWALK_CONFIG_DIR"] = str(tmp_path / "config")
    env["ARCHWALK_CACHE_DIR"] = str(tmp_path / "cache")
    return env
