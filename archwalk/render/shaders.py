"""GLSL sources from ``archwalk/shaders/`` with ``#include "name.glsl"`` and program building.

A source file holds no ``#version`` line: `load_source` writes ``#version 330 core``, then the
``#extension`` lines of the file and its includes (GLSL wants them before any other code), then
the caller's ``#define``s, then the file with its includes expanded (recursively; a file
included twice is expanded once, and a cycle is an error).  Each file gets a ``#line 1 <n>``
directive so that the driver's error log can be translated back to ``file.glsl:line``.
`build_program` can hand a fragment shader's uniforms over as flat varyings (`flat_uniforms`),
which the full-screen passes do.
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path, PurePath

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
_EXTENSION = re.compile(r"^\s*#\s*extension\b")
# Mesa: "0:12(3): error: ..."; NVIDIA: "0(12) : error ..."
_LOG_LOCATION = re.compile(r"^(\d+)[:(](\d+)\)?")


class ShaderError(RuntimeError):
    """A GLSL file is missing, includes itself, or does not compile; the message names the file."""


def read_shader_file(name) -> str:
    """A file of archwalk/shaders by name, or any file given as a `pathlib.Path` (a pass kept
    outside the package; its ``#include``s still come from archwalk/shaders)."""
    if isinstance(name, PurePath):
        try:
            return Path(name).read_text(encoding="utf-8")
        except OSError as exc:
            raise ShaderError(f"shader file {str(name)!r} cannot be read ({exc})") from None
    try:
        return resources.files("archwalk.shaders").joinpath(name).read_text(encoding="utf-8")
    except (FileNotFoundError, OSError) as exc:
        raise ShaderError(f"shader file {name!r} not found in archwalk/shaders ({exc})") from None


def load_source(name: str, defines: dict | None = None) -> tuple[str, list[str]]:
    """(GLSL text, file names by source-string number) for ``name`` with includes expanded."""
    files: list[str] = []
    lines: list[str] = []
    extensions: list[str] = []
    done: set[str] = set()

    def expand(fname: str, stack: tuple[str, ...]):
        if fname in stack:
            raise ShaderError(f"shader include cycle: {' -> '.join(map(str, stack + (fname,)))}")
        if fname in done:
            return
        done.add(fname)
        number = len(files)
        files.append(str(fname))
        lines.append(f"#line 1 {number}")
        for lineno, line in enumerate(read_shader_file(fname).splitlines(), start=1):
            match = _INCLUDE.match(line)
            if match:
                expand(match.group(1), stack + (fname,))
                lines.append(f"#line {lineno + 1} {number}")
            elif _EXTENSION.match(line):
                extensions.append(line.strip())
                lines.append("")           # keeps the file's line numbers
            else:
                lines.append(line)

    expand(name, ())
    head = ["#version 330 core", *dict.fromkeys(extensions)]
    head += [f"#define {key} {value}" for key, value in (defines or {}).items()]
    return "\n".join(head + lines) + "\n", files


def _translate_log(log: str, files: list[str]) -> str:
    out = []
    for line in log.splitlines():
        match = _LOG_LOCATION.match(line.strip())
        if match and int(match.group(1)) < len(files):
            line = f"{files[int(match.group(1))]}:{match.group(2)}: " + line.strip()[match.end():].lstrip("): ")
        out.append(line)
    return "\n".join(out)


# A plain uniform (one name; not an array, sampler or bool, which cannot be varyings).
_PLAIN_UNIFORM = re.compile(
    r"^\s*uniform\s+((?:[iu]?vec[234])|(?:mat[234](?:x[234])?)|float|int|uint)\s+(\w+)\s*;")
_LINE_DIRECTIVE = re.compile(r"^\s*#\s*line\s+(\d+)\s+(\d+)\s*$")
_MAIN = re.compile(r"^\s*void\s+main\s*\(\s*\)\s*\{\s*$")
# Varying locations the moved uniforms may take at most: llvmpipe offers 32 vec4 locations (GL
# 3.3 promises only 15), and the vertex shader's own outputs need a few (see `_flat_budget`).
FLAT_LOCATIONS = 28
_OWN_LOCATIONS = 4


def _flat_budget(ctx) -> int:
    try:
        limit = int(ctx.info.get("GL_MAX_VARYING_VECTORS", 15))
    except (AttributeError, TypeError, ValueError):
        limit = 15
    return max(0, min(FLAT_LOCATIONS, limit - _OWN_LOCATIONS))


def _locations(typ: str) -> int:
    return int(typ[3]) if typ.startswith("mat") else 1


def flat_uniforms(vs: str, fs: str, budget: int = FLAT_LOCATIONS) -> tuple[str, str]:
    """(vertex, fragment) GLSL with the fragment shader's plain uniforms declared in the vertex
    shader instead and handed over as ``flat`` varyings: the same values bit for bit, and the
    same uniform names in the program, so callers set them as before.  ``vs`` must have a
    ``void main() {`` line (without one both come back unchanged); uniforms beyond ``budget``
    varying locations stay uniforms (`build_program` sets it from the context's
    GL_MAX_VARYING_VECTORS).

    Why: on llvmpipe a fragment shader pays for its uniforms per pixel, and much less for flat
    varyings: in benchmarks/bench_flat_uniforms.py, 16 uniform floats cost about 0.1 ms each
    more than as flat varyings in a 1280x720 pass, and the lighting pass (57 uniform
    components) went from 28 to 21 ms.  A full-screen pass runs its vertex shader 3 times a
    frame, so the move is free there.  Not for meshes: there every vertex would copy them
    (the G-buffer pass got slower)."""
    moved = []
    out = []
    used = 0
    line_no, file_no = 1, 0       # the number GLSL gives the next line (for error logs)
    for line in fs.splitlines():
        directive = _LINE_DIRECTIVE.match(line)
        m = _PLAIN_UNIFORM.match(line)
        if directive:
            line_no, file_no = int(directive.group(1)), int(directive.group(2))
            out.append(line)
            continue
        line_no += 1
        if (m is None or used + _locations(m.group(1)) > budget
                or any(name == m.group(2) for _, name in moved)):
            out.append(line)
            continue
        typ, name = m.groups()
        used += _locations(typ)
        moved.append((typ, name))
        out.append(f"flat in {typ} vf_{name};")
        out.append(f"#define {name} vf_{name}")
        out.append(f"#line {line_no} {file_no}")
    if not moved or not any(_MAIN.match(line) for line in vs.splitlines()):
        return vs, fs
    vs_out = []
    line_no, file_no = 1, 0
    for line in vs.splitlines():
        directive = _LINE_DIRECTIVE.match(line)
        if directive:
            line_no, file_no = int(directive.group(1)), int(directive.group(2))
        else:
            line_no += 1
        if not _MAIN.match(line):
            vs_out.append(line)
            continue
        # before main: declarations (a uniform the vertex shader has already is shared)
        for typ, name in moved:
            if not re.search(rf"^\s*uniform\s+{typ}\s+{name}\s*;", vs, re.M):
                vs_out.append(f"uniform {typ} {name};")
            vs_out.append(f"flat out {typ} vf_{name};")
        vs_out.append(f"#line {line_no - 1} {file_no}")
        vs_out.append(line)
        vs_out.append(" ".join(f"vf_{name} = {name};" for _, name in moved))
        vs_out.append(f"#line {line_no} {file_no}")
    return "\n".join(vs_out) + "\n", "\n".join(out) + "\n"


def build_program(ctx, vertex: str, fragment: str, defines: dict | None = None,
                  flat: bool = False):
    """A moderngl.Program from two shader files; `ShaderError` names the file that failed.
    ``flat``: pass the fragment shader's plain uniforms as flat varyings (`flat_uniforms`);
    for vertex shaders that run a handful of times a frame (full-screen passes)."""
    vs, vs_files = load_source(vertex, defines)
    fs, fs_files = load_source(fragment, defines)
    if flat:
        vs, fs = flat_uniforms(vs, fs, _flat_budget(ctx))
    try:
        return ctx.program(vertex_shader=vs, fragment_shader=fs)
    except Exception as exc:  # moderngl.Error carries the driver's log
        text = str(exc)
        stage = fragment if "fragment_shader" in text else vertex
        files = fs_files if stage == fragment else vs_files
        raise ShaderError(f"{stage} (with defines {defines or {}}) failed to build:\n"
                          f"{_translate_log(text, files)}") from None
