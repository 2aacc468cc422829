"""Every file of the bad-input corpus (tests/corpus/make_corpus.py) through ``archwalk info``
in-process: refused with exit 2 and exactly one line ``archwalk: error: <file>: <problem>``, or
loaded (exit 0) with the expected warning; never exit 1 (an internal error), never a traceback,
never a network access.  Each case says in the corpus why its outcome is the right one.

The real-process behaviour (memory limit, timeout, ``archwalk render``) is in
tests/test_bad_input_process.py.
"""

from __future__ import annotations

import json
import os
import warnings

import pytest

from archwalk.cli import main
from corpus.harness import NetworkGuard, case_list, corpus_module

CASES = case_list()


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """(folder, {relative path: Case}) of a freshly generated corpus."""
    folder = tmp_path_factory.mktemp("corpus")
    cases = corpus_module().make_corpus(str(folder))
    return folder, {c.path: c for c in cases}


@pytest.fixture
def isolated(monkeypatch, tmp_path):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("ARCHWALK_DEBUG", raising=False)
    return NetworkGuard(monkeypatch)


def run_info(path: str, capsys) -> tuple[int, str, str]:
    """Exit code, stdout, stderr of ``archwalk info --json``; Python warnings (which a real
    process prints on stderr, e.g. numpy's RuntimeWarning on inf) count as stderr lines."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc = main(["info", path, "--json", "--no-cache"])
    out, err = capsys.readouterr()
    err += "".join(f"python warning: {w.category.__name__}: {w.message} ({w.filename}:{w.lineno})\n"
                   for w in caught)
    return rc, out, err


def check_outcome(case, path: str, rc: int, out: str, err: str) -> None:
    """Assert that ``archwalk info`` gave ``case.expect`` for ``path``."""
    assert rc != 1, f"internal error (a bug, not bad input): {err.strip()}"
    assert "Traceback" not in err and "Traceback" not in out
    if case.expect == "error":
        assert rc == 2, f"expected a refusal, got exit {rc}: {out[:300]}"
        lines = err.splitlines()
        assert len(lines) == 1, f"expected exactly one stderr line, got {lines!r}"
        prefix = f"archwalk: error: {path}: "
        assert lines[0].startswith(prefix), lines[0]
        problem = lines[0][len(prefix):]
        assert problem.strip(), "the error line names no problem"
        if case.match:
            assert case.match.lower() in problem.lower(), problem
        assert out == ""
        return
    assert rc == 0, f"expected the file to load, got exit {rc}: {err.strip()}"
    assert err == "", f"a usable file prints nothing on stderr (info lists warnings): {err}"
    info = json.loads(out)
    assert info["triangle_count"] > 0
    warnings = info["warnings"]
    if case.expect == "warn":
        assert warnings, "expected a warning"
        if case.match:
            assert any(case.match.lower() in w.lower() for w in warnings), warnings
    else:
        assert warnings == [], f"expected a clean load: {warnings}"


@pytest.mark.parametrize("case", CASES, ids=[c.path for c in CASES])
def test_corpus_file_through_info(case, corpus, isolated, capsys):
    folder, cases = corpus
    path = os.path.join(str(folder), case.path)
    rc, out, err = run_info(path, capsys)
    check_outcome(cases[case.path], path, rc, out, err)
    assert isolated.calls == [], f"network access attempted: {isolated.calls}"


def test_corpus_is_small_and_deterministic(tmp_path):
    """Same bytes every time, and every file small (the corpus tests limits, not disks)."""
    module = corpus_module()
    digests = []
    for run in ("a", "b"):
        root = tmp_path / run
        module.make_corpus(str(root))
        files = sorted(p for p in root.rglob("*") if p.is_file() and not p.is_symlink())
        digests.append([(str(p.relative_to(root)), p.read_bytes()) for p in files])
        assert files and max(p.stat().st_size for p in files) < 300_000
    assert digests[0] == digests[1]
    kinds = {c.expect for c in CASES}
    assert kinds == {"error", "warn", "ok"}
    assert len(CASES) >= 100


def test_unreadable_file_is_refused(corpus, isolated, capsys, monkeypatch):
    """No read permission: as root chmod 000 does not stop reads, so os.access is mocked to
    say what it says for an ordinary user on a mode-000 file."""
    folder, _ = corpus
    path = os.path.join(str(folder), "gltf/valid_reference.glb")
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, *a, **k: False
                        if os.fspath(p) == path else real_access(p, mode, *a, **k))
    rc, out, err = run_info(path, capsys)
    assert rc == 2 and out == ""
    assert err.splitlines() == [
        f"archwalk: error: {path}: permission denied (cannot read the file)"]


DENIED_OPENS = [
    # (model, the file whose open() fails, outcome)
    ("gltf/valid_reference.glb", "gltf/valid_reference.glb", "error"),
    ("obj/huge_count_comment.obj", "obj/huge_count_comment.obj", "error"),
    ("stl/degenerate_only.stl", "stl/degenerate_only.stl", "error"),
    ("gltf/valid_external.gltf", "gltf/tri.bin", "error"),       # the geometry is gone
    ("gltf/image_ok_reference.glb", "gltf/real.png", "warn"),    # only the texture is gone
    ("obj/mtllib_twice.obj", "obj/loop_b.mtl", "warn"),          # only the colours are gone
]


@pytest.mark.parametrize("model, denied, expect", DENIED_OPENS,
                         ids=[f"{m}-denies-{d.split('/')[-1]}" for m, d, _ in DENIED_OPENS])
def test_permission_error_on_open(model, denied, expect, corpus, isolated, capsys, monkeypatch):
    """A file that os.access allows but open() refuses (ACLs, network file systems, a race with
    chmod; as root the only way to get one): the model itself or its .bin -> one line, exit 2;
    a texture or MTL -> a warning naming the problem."""
    import builtins

    folder, _ = corpus
    path = os.path.join(str(folder), model)
    denied_path = os.path.join(str(folder), denied)
    real_open = builtins.open

    def guarded(file, *args, **kwargs):
        if isinstance(file, (str, os.PathLike)) and os.path.abspath(file) == denied_path:
            raise PermissionError(13, "Permission denied", os.fspath(file))
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", guarded)
    rc, out, err = run_info(path, capsys)
    monkeypatch.setattr(builtins, "open", real_open)
    if expect == "error":
        lines = err.splitlines()
        assert rc == 2 and len(lines) == 1, (rc, err)
        assert lines[0].startswith(f"archwalk: error: {path}: ")
        assert "permission denied" in lines[0].lower()
    else:
        assert rc == 0 and err == "", err
        warnings_ = json.loads(out)["warnings"]
        assert any("permission denied" in w.lower() for w in warnings_), warnings_


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root reads mode-000 files anyway; covered by the mocked tests above")
def test_mode_000_file_is_refused(tmp_path, isolated, capsys):
    path = tmp_path / "locked.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    path.chmod(0)
    try:
        rc, out, err = run_info(str(path), capsys)
    finally:
        path.chmod(0o644)
    assert rc == 2 and len(err.splitlines()) == 1 and "permission denied" in err.lower()
