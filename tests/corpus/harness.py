"""Shared pieces of the bad-input tests (tests/test_bad_input_*.py, tests/test_fuzz_loaders.py):
the corpus generator and a network guard.  Imported as ``corpus.harness`` (pytest puts tests/
on sys.path; tests/corpus is a namespace package)."""

from __future__ import annotations

import socket
import tempfile
import urllib.request


def corpus_module():
    """`tests/corpus/make_corpus.py` as a module."""
    from corpus import make_corpus

    return make_corpus


def case_list():
    """The corpus cases (generated into a throwaway folder: pytest needs them at collection)."""
    with tempfile.TemporaryDirectory() as scratch:
        return corpus_module().make_corpus(scratch)


class NetworkGuard:
    """Replaces the ways Python code reaches the network with recorders that refuse: ``calls``
    lists what was attempted (a loader that catches the refusal still shows up here)."""

    def __init__(self, monkeypatch):
        self.calls: list[str] = []

        def refuse(what):
            def _refused(*args, **kwargs):
                self.calls.append(f"{what}{args[:2]!r}")
                raise OSError(f"network access attempted in a test: {what}")
            return _refused

        monkeypatch.setattr(socket.socket, "connect", refuse("socket.connect"))
        monkeypatch.setattr(socket.socket, "connect_ex", refuse("socket.connect_ex"))
        monkeypatch.setattr(socket, "create_connection", refuse("socket.create_connection"))
        monkeypatch.setattr(socket, "getaddrinfo", refuse("socket.getaddrinfo"))
        monkeypatch.setattr(urllib.request, "urlopen", refuse("urllib.request.urlopen"))
