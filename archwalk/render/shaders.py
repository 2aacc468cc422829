"""GLSL sources from ``archwalk/shaders/`` with ``#include "name.glsl"`` and program building.

A source file holds no ``#version`` line: `load_source` writes ``#version 330 core``, then the
caller's ``#define``s, then the file with its includes expanded (recursively; a file included
twice is expanded once, and a cycle is an error).  Each file gets a ``#line 1 <n>`` directive so
that the driver's error log can be translated back to ``file.glsl:line``.
"""

from __future__ import annotations

import re
from importlib import resources

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
# Mesa: "0:12(3): error: ..."; NVIDIA: "0(12) : error ..."
_LOG_LOCATION = re.compile(r"^(\d+)[:(](\d+)\)?")


class ShaderError(RuntimeError):
    """A GLSL file is missing, includes itself, or does not compile; the message names the file."""


def read_shader_file(name: str) -> str:
    try:
        return resources.files("archwalk.shaders").joinpath(name).read_text(encoding="utf-8")
    except (FileNotFoundError, OSError) as exc:
        raise ShaderError(f"shader file {name!r} not found in archwalk/shaders ({exc})") from None


def load_source(name: str, defines: dict | None = None) -> tuple[str, list[str]]:
    """(GLSL text, file names by source-string number) for ``name`` with includes expanded."""
    files: list[str] = []
    lines = ["#version 330 core"]
    for key, value in (defines or {}).items():
        lines.append(f"#define {key} {value}")
    done: set[str] = set()

    def expand(fname: str, stack: tuple[str, ...]):
        if fname in stack:
            raise ShaderError(f"shader include cycle: {' -> '.join(stack + (fname,))}")
        if fname in done:
            return
        done.add(fname)
        number = len(files)
        files.append(fname)
        lines.append(f"#line 1 {number}")
        for lineno, line in enumerate(read_shader_file(fname).splitlines(), start=1):
            match = _INCLUDE.match(line)
            if match:
                expand(match.group(1), stack + (fname,))
                lines.append(f"#line {lineno + 1} {number}")
            else:
                lines.append(line)

    expand(name, ())
    return "\n".join(lines) + "\n", files


def _translate_log(log: str, files: list[str]) -> str:
    out = []
    for line in log.splitlines():
        match = _LOG_LOCATION.match(line.strip())
        if match and int(match.group(1)) < len(files):
            line = f"{files[int(match.group(1))]}:{match.group(2)}: " + line.strip()[match.end():].lstrip("): ")
        out.append(line)
    return "\n".join(out)


def build_program(ctx, vertex: str, fragment: str, defines: dict | None = None):
    """A moderngl.Program from two shader files; `ShaderError` names the file that failed."""
    vs, vs_files = load_source(vertex, defines)
    fs, fs_files = load_source(fragment, defines)
    try:
        return ctx.program(vertex_shader=vs, fragment_shader=fs)
    except Exception as exc:  # moderngl.Error carries the driver's log
        text = str(exc)
        stage = fragment if "fragment_shader" in text else vertex
        files = fs_files if stage == fragment else vs_files
        raise ShaderError(f"{stage} (with defines {defines or {}}) failed to build:\n"
                          f"{_translate_log(text, files)}") from None
