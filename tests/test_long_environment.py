"""A machine without what archwalk needs — no EGL, an OpenGL older than 3.3, no display — gets
exit code 2 and one line naming what is missing and what to install, never a traceback.

The missing pieces are emulated in a child process: ``__EGL_VENDOR_LIBRARY_FILENAMES`` pointing
at no file makes libglvnd find no EGL driver; ``MESA_GL_VERSION_OVERRIDE=3.1`` makes Mesa offer
OpenGL 3.1 only; no ``DISPLAY`` for the window."""

from __future__ import annotations

import subprocess
import sys

import pytest

NO_EGL = {"__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent/egl_vendor.json"}
OLD_GL = {"MESA_GL_VERSION_OVERRIDE": "3.1"}
INSTALL_HINT = "apt-get install libegl-mesa0 libegl1 libgl1-mesa-dri"


def run_archwalk(args, env, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "archwalk", *args], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    return proc.returncode, proc.stdout, proc.stderr


def render_args(repo_root, tmp_path):
    return ["render", str(repo_root / "assets" / "house.glb"), "-o", str(tmp_path / "out.png"),
            "--size", "32x24"]


def assert_one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    assert lines[0].startswith("archwalk: error: ")
    return lines[0]


def test_render_works_here(repo_root, tmp_path, subprocess_env):
    """The baseline: with the machine as it is, the same command succeeds."""
    code, _, err = run_archwalk(render_args(repo_root, tmp_path), subprocess_env, tmp_path)
    assert code == 0, err
    assert (tmp_path / "out.png").stat().st_size > 0


def test_render_without_egl(repo_root, tmp_path, subprocess_env):
    code, _, err = run_archwalk(render_args(repo_root, tmp_path), {**subprocess_env, **NO_EGL},
                                tmp_path)
    assert code == 2
    line = assert_one_line(err)
    assert "EGL" in line and "no EGL/OpenGL 3.3 driver found" in line
    assert INSTALL_HINT in line
    assert not (tmp_path / "out.png").exists()


def test_render_with_opengl_older_than_3_3(repo_root, tmp_path, subprocess_env):
    code, _, err = run_archwalk(render_args(repo_root, tmp_path), {**subprocess_env, **OLD_GL},
                                tmp_path)
    assert code == 2
    line = assert_one_line(err)
    assert "OpenGL 3.1" in line and "older than the 3.3" in line   # what it has, what it needs
    assert INSTALL_HINT in line and "update the graphics driver" in line


@pytest.mark.parametrize("env", [NO_EGL, OLD_GL], ids=["no-egl", "gl-3.1"])
def test_walk_with_the_id_buffer_needs_gl_too(repo_root, tmp_path, subprocess_env, env):
    args = ["walk", str(repo_root / "assets" / "house.glb"), "--collision", "idbuffer",
            "--distance", "0.5"]
    code, _, err = run_archwalk(args, {**subprocess_env, **env}, tmp_path)
    assert code == 2
    assert INSTALL_HINT in assert_one_line(err)


def test_window_without_a_display(repo_root, tmp_path, subprocess_env):
    assert "DISPLAY" not in subprocess_env
    code, _, err = run_archwalk([str(repo_root / "assets" / "house.glb")], subprocess_env,
                                tmp_path)
    assert code == 2
    line = assert_one_line(err)
    assert "no display found" in line and "DISPLAY" in line
    assert "archwalk render" in line      # what to do instead
