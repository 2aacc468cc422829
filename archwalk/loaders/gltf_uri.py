"""Resolving the URIs that a model file refers to (glTF buffers and images, three.js images).

A model file is untrusted input that a user double-clicks, so the policy is strict:

* ``data:`` URIs are decoded in memory (``;base64`` or percent-encoded payloads).
* ``http:``, ``https:``, ``file:`` and every other scheme are never fetched or opened.
* Anything else is a relative path: percent-decoded (``%20`` -> space), backslashes read as
  ``/`` (some Windows exporters write them), resolved against the model file's folder.  A path
  that is absolute (``/etc/passwd``, ``C:/x.png``) or that leaves that folder through ``..`` is
  refused, so a model can only read files that sit beside it or below it.  The check is on the
  path as written: symbolic links inside the folder are followed.  A file that is not found is
  looked up again ignoring case (models exported on Windows or macOS often say ``Wood.PNG``
  for ``wood.png``).

Callers decide what a refusal means: a missing glTF buffer stops the load (the geometry is
gone), a missing image becomes a warning and the material keeps its base colour.
"""

from __future__ import annotations

import base64
import binascii
import os
import re
import urllib.parse

# Larger external files than this are refused before reading (a glTF buffer or an image).
MAX_EXTERNAL_BYTES = 4 * 1024 * 1024 * 1024

_DRIVE = re.compile(r"^[A-Za-z]:[/\\]")
_SCHEME = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]*):")


class UriError(Exception):
    """The URI cannot be used; ``str(exc)`` is a one-line reason."""


def describe(uri: str) -> str:
    """A short printable name for messages: a data URI is summarised, not printed whole."""
    if uri[:5].lower() == "data:":
        head = uri.split(",", 1)[0]
        return f"{head[:60]},... ({len(uri)} characters)"
    return uri if len(uri) <= 200 else uri[:200] + "..."


def is_data_uri(uri: str) -> bool:
    return uri[:5].lower() == "data:"


def decode_data_uri(uri: str) -> bytes:
    """The bytes of a ``data:[<mediatype>][;base64],<payload>`` URI."""
    header, sep, payload = uri[5:].partition(",")
    if not sep:
        raise UriError("data URI has no ',' before its payload")
    if header.lower().endswith(";base64"):
        try:
            # Percent-escapes inside base64 are legal in URIs (rare); unquote only if present.
            text = urllib.parse.unquote(payload) if "%" in payload else payload
            # Strict: characters outside the alphabet mean a damaged URI, not noise to skip.
            text = "".join(text.split())
            return base64.b64decode(text.encode("ascii", "strict"), validate=True)
        except (binascii.Error, UnicodeEncodeError, ValueError) as exc:
            raise UriError(f"data URI is not valid base64 ({exc})") from None
    return urllib.parse.unquote_to_bytes(payload)


def local_path(uri: str, base_dir: str) -> str:
    """The file a relative ``uri`` names inside ``base_dir``; `UriError` if it is remote,
    absolute or leaves ``base_dir``."""
    if not isinstance(uri, str) or not uri.strip():
        raise UriError("empty URI")
    text = urllib.parse.unquote(uri.strip()).replace("\\", "/")
    if _DRIVE.match(text) or text.startswith("/"):
        raise UriError("absolute paths are refused (only files in the model's folder are read)")
    scheme = _SCHEME.match(text)
    if scheme:
        name = scheme.group(1).lower()
        if name in ("http", "https", "ftp"):
            raise UriError("remote URLs are never fetched")
        if name == "file":
            raise UriError("file: URLs are refused (only relative paths in the model's folder)")
        raise UriError(f"unsupported URI scheme '{name}:'")
    # Drop a query or fragment, which name no part of a local file.
    text = text.split("#", 1)[0].split("?", 1)[0]
    rel = os.path.normpath(text)
    if rel == ".." or rel.startswith(".." + os.sep) or os.path.isabs(rel):
        raise UriError("paths that leave the model's folder ('..') are refused")
    return os.path.join(os.path.abspath(base_dir), rel)


def _ignoring_case(path: str, base_dir: str) -> str | None:
    """The existing file that ``path`` (inside ``base_dir``) names when case is ignored, if
    exactly one matches at each level."""
    current = base_dir
    for part in os.path.relpath(path, base_dir).split(os.sep):
        candidate = os.path.join(current, part)
        if not os.path.exists(candidate):
            try:
                matches = [n for n in os.listdir(current) if n.lower() == part.lower()]
            except OSError:
                return None
            if len(matches) != 1:
                return None
            candidate = os.path.join(current, matches[0])
        current = candidate
    return current


def read_uri(uri: str, base_dir: str,
             max_bytes: int = MAX_EXTERNAL_BYTES) -> tuple[bytes, str | None]:
    """(bytes, file path or None for a data URI).  Raises `UriError` with the reason."""
    if not isinstance(uri, str):
        raise UriError(f"URI must be a string, not {type(uri).__name__}")
    if is_data_uri(uri):
        return decode_data_uri(uri), None
    path = local_path(uri, base_dir)
    if not os.path.exists(path):
        path = _ignoring_case(path, os.path.abspath(base_dir)) or path
    try:
        size = os.path.getsize(path)
        if size > max_bytes:
            raise UriError(f"file is {size} bytes, more than the {max_bytes} allowed")
        with open(path, "rb") as fh:
            return fh.read(), path
    except FileNotFoundError:
        raise UriError("file not found") from None
    except IsADirectoryError:
        raise UriError("is a directory, not a file") from None
    except OSError as exc:
        raise UriError(exc.strerror or str(exc)) from None
