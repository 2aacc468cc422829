"""The bad-input corpus through real ``python -m archwalk`` processes, under a 2 GiB address-space
limit (RLIMIT_AS) so that trusting a header's count (a 4e9-triangle STL, a 2^32-element
accessor, a 100000x100000 PNG) shows up as MemoryError / an internal error instead of passing on
a big machine; with a 30 s timeout so that a hang fails instead of stalling the suite.

``archwalk info`` runs for a handful of the heaviest cases (the rest run in-process in
tests/test_bad_input_corpus.py); ``archwalk render --size 160x120`` for the cases marked
``render`` in the corpus: refusals exit 2 with one line, usable files write a 160x120 PNG.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys

import pytest

from corpus.harness import case_list, corpus_module

CASES = {c.path: c for c in case_list()}
ADDRESS_SPACE_LIMIT = 2 * 1024 ** 3
TIMEOUT_S = 30
# The heaviest claims and the deepest structures, plus one clean file for comparison.
INFO_IN_PROCESS = ["gltf/valid_reference.glb", "gltf/huge_count.glb", "gltf/huge_count_sparse.glb",
                   "gltf/json_deep_nesting.glb", "gltf/image_bomb.glb", "obj/texture_bomb.obj",
                   "ply/lying_vertex_count.ply", "ply/lying_face_count_binary.ply",
                   "stl/count_exceeds_size.stl", "other/off_lying.off", "obj/model.obj",
                   # Python warnings print on stderr only in a real process:
                   "gltf/image_bomb_100m.glb", "stl/inf_ascii.stl", "obj/inf_quad.obj",
                   # a small file that expands to 3-4e7 vertices by reuse:
                   "gltf/reuse_bomb.glb", "threejs/reuse_bomb.json", "other/reuse_bomb.3mf"]
RENDER = [path for path, case in CASES.items() if case.render]


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE_LIMIT, ADDRESS_SPACE_LIMIT))


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("corpus")
    corpus_module().make_corpus(str(folder))
    return folder


def run_archwalk(args: list[str], env: dict) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "archwalk", *args], env=env,
                          capture_output=True, text=True, timeout=TIMEOUT_S,
                          preexec_fn=_limit_memory)


def check_refusal(proc: subprocess.CompletedProcess, path: str, match: str | None) -> None:
    assert "Traceback" not in proc.stderr and "MemoryError" not in proc.stderr, proc.stderr
    assert proc.returncode == 2, f"exit {proc.returncode}: {proc.stderr.strip()}"
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"archwalk: error: {path}: ") and len(lines[0]) > len(path) + 20
    if match:
        assert match.lower() in lines[0].lower(), lines[0]


def test_limit_catches_absurd_allocations(subprocess_env):
    """The limit is real: a child that allocates 3 GiB under it dies with MemoryError, so the
    tests below would see an absurd allocation rather than let it pass."""
    code = "import numpy as np; np.ones(3 * 1024**3, dtype=np.uint8)"
    proc = subprocess.run([sys.executable, "-c", code], env=subprocess_env, capture_output=True,
                          text=True, timeout=TIMEOUT_S, preexec_fn=_limit_memory)
    assert proc.returncode != 0 and "MemoryError" in proc.stderr


@pytest.mark.parametrize("rel", INFO_IN_PROCESS)
def test_info_in_a_limited_process(rel, corpus, subprocess_env):
    case = CASES[rel]
    path = os.path.join(str(corpus), rel)
    proc = run_archwalk(["info", path, "--json", "--no-cache"], subprocess_env)
    assert proc.returncode != 1, f"internal error: {proc.stderr.strip()}"
    if case.expect == "error":
        check_refusal(proc, path, case.match)
    else:
        assert proc.returncode == 0, proc.stderr
        assert proc.stderr == "", "info lists the warnings on stdout; stderr stays empty"
        info = json.loads(proc.stdout)
        assert info["triangle_count"] > 0
        assert bool(info["warnings"]) == (case.expect == "warn"), info["warnings"]


@pytest.mark.parametrize("rel", RENDER)
def test_render_in_a_limited_process(rel, corpus, subprocess_env, tmp_path):
    from PIL import Image

    case = CASES[rel]
    path = os.path.join(str(corpus), rel)
    out = tmp_path / "out.png"
    proc = run_archwalk(["render", path, "-o", str(out), "--size", "160x120", "--no-cache"],
                        subprocess_env)
    assert proc.returncode != 1, f"internal error: {proc.stderr.strip()}"
    if case.expect == "error":
        check_refusal(proc, path, case.match)
        assert not out.exists()
        return
    assert proc.returncode == 0, proc.stderr
    stray = [line for line in proc.stderr.splitlines()
             if not line.startswith("archwalk: warning: ")]
    assert stray == [], f"stderr holds more than archwalk's warnings: {stray}"
    with Image.open(out) as img:
        assert img.size == (160, 120)


def test_render_prints_load_warnings(corpus, subprocess_env, tmp_path):
    path = os.path.join(str(corpus), "obj/missing_mtl.obj")
    proc = run_archwalk(["render", path, "-o", str(tmp_path / "o.png"), "--size", "160x120",
                         "--no-cache"], subprocess_env)
    assert proc.returncode == 0
    assert any(line.startswith("archwalk: warning: ") and "nowhere.mtl" in line
               for line in proc.stderr.splitlines()), proc.stderr
