"""The documentation cannot rot: every command it shows is run, and what it claims about the
code is checked against the code.

* **Commands.**  Every fenced ```sh / ```console block in README.md
  and docs/*.md is parsed (console: lines starting with ``$ `` are commands, the rest is
  output; sh: every non-comment line).  Each command must be an ``archwalk ...`` line; it is
  run as ``python -m archwalk ...`` (PYTHONPATH = this checkout) in a fresh folder per document
  that holds the sample house as ``house.glb``, as ``model.obj`` the same house written the
  way a Z-up CAD tool in centimetres would write it (for the ``--up``/``--units`` examples),
  and ``table.obj`` + ``table.mtl``, one quad whose texture is missing.  Each must exit 0, or the code written after it as ``# exits N``.  Viewer lines
  (``archwalk`` without a sub-command) with a scripting flag (``--frames``, ``--record``,
  ``--replay``, ``--screenshot-at``, ``--print-stats``) run under the Xvfb fixture; plain ones
  (``archwalk house.glb --fov 70``), which would wait for a person, are checked by parsing them
  with the viewer's own argument and settings code.  ``--install-desktop`` and
  ``--uninstall-desktop`` run for real on Linux, with ``XDG_DATA_HOME`` and ``XDG_CONFIG_HOME``
  in the test's folder.  A block that is not
  meant to run (installing, long benchmarks) is marked by ``<!-- not-run: reason -->`` on the
  line before its fence; anything else in a runnable block is an error, so an unmarked
  ``pip install`` cannot slip past.
* **Claims.**  The README's test command is the one .ci/run runs; images the docs link exist
  and stay under 2 MB together; every pass of the renderer's frame graph and every settings
  field is named in the developer/user docs; every ``--flag`` the docs give for a command
  exists in that command's parser.
"""

from __future__ import annotations

import dataclasses
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
RUN_LANGS = {"sh", "console", "bash", "shell"}
NOT_RUN = re.compile(r"<!--\s*not-run:\s*\S.*-->")
EXPECT_RC = re.compile(r"#\s*exits?\s+(\d+)\s*$")
SHELL_META = {"|", "||", "&&", ";", ">", ">>", "<", "2>", "&"}
COMMAND_TIMEOUT_S = 120
IMAGES_MAX_BYTES = 2 * 1024 * 1024


def doc_files() -> list[Path]:
    files = [REPO / "README.md"] + sorted(DOCS.glob("*.md"))
    seen, out = set(), []
    for f in files:
        if f.is_file() and f not in seen:
            seen.add(f)
            out.append(f)
    return out


@dataclass
class Command:
    doc: Path
    line: int          # 1-based line of the command in the document
    text: str          # as written (continuations joined)
    expect_rc: int


@dataclass
class Block:
    doc: Path
    line: int
    lang: str
    lines: list[str]
    run: bool


def parse_blocks(path: Path) -> list[Block]:
    """Fenced code blocks of a Markdown file, with whether they are marked not-run."""
    blocks: list[Block] = []
    lines = path.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        m = re.match(r"^\s*```\s*([A-Za-z0-9_+-]*)", lines[i])
        if not m:
            i += 1
            continue
        lang = m.group(1).lower()
        prev = next((lines[j] for j in range(i - 1, -1, -1) if lines[j].strip()), "")
        start = i
        body = []
        i += 1
        while i < len(lines) and not re.match(r"^\s*```\s*$", lines[i]):
            body.append(lines[i])
            i += 1
        i += 1
        blocks.append(Block(path, start + 1, lang, body, run=not NOT_RUN.search(prev)))
    return blocks


def commands_of(block: Block) -> list[Command]:
    """The command lines of a runnable sh/console block (``\\`` continuations joined)."""
    out: list[Command] = []
    pending, pending_line = "", 0
    for offset, raw in enumerate(block.lines, start=block.line + 1):
        line = raw.rstrip()
        if not pending:
            if block.lang == "console":
                if not line.lstrip().startswith("$ "):
                    continue           # output shown in the docs
                line = line.lstrip()[2:]
            elif not line.strip() or line.strip().startswith("#"):
                continue
            pending_line = offset
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        text = (pending + line).strip()
        pending = ""
        m = EXPECT_RC.search(text)
        rc = int(m.group(1)) if m else 0
        out.append(Command(block.doc, pending_line, text, rc))
    return out


def all_commands() -> list[Command]:
    cmds = []
    for doc in doc_files():
        for block in parse_blocks(doc):
            if block.run and block.lang in RUN_LANGS:
                cmds.extend(commands_of(block))
    return cmds


def split_command(cmd: Command) -> tuple[dict, list[str]]:
    """(environment assignments, argv starting with 'archwalk'); fails on shell syntax."""
    words = shlex.split(cmd.text, comments=True)
    env = {}
    while words and re.fullmatch(r"[A-Z_][A-Z0-9_]*=.*", words[0]):
        k, v = words.pop(0).split("=", 1)
        env[k] = v
    where = f"{cmd.doc.relative_to(REPO)}:{cmd.line}"
    bad = [w for w in words if w in SHELL_META]
    assert not bad, (f"{where}: {cmd.text!r} uses shell syntax {bad}; write plain commands or "
                     "mark the block <!-- not-run: reason -->")
    assert words and words[0] == "archwalk", (
        f"{where}: {cmd.text!r} is not an 'archwalk' command; mark its block "
        "<!-- not-run: reason --> if it is not meant to be run by the docs check")
    return env, words


def is_viewer(argv: list[str]) -> bool:
    from archwalk.cli import SUBCOMMANDS

    rest = argv[1:]
    if any(a in ("-h", "--help", "--version") for a in rest):
        return False
    return not (rest and rest[0] in SUBCOMMANDS)


# A one-quad OBJ whose MTL names a texture that is not there (the troubleshooting example).
TABLE_OBJ = """mtllib table.mtl
o Table
v 0 0 0
v 1 0 0
v 1 0 1
v 0 0 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
usemtl Wood
f 1/1 2/2 3/3 4/4
"""
TABLE_MTL = "newmtl Wood\nmap_Kd textures/wood.jpg\n"

SCRIPTING_FLAGS = {"--frames", "--record", "--replay", "--screenshot-at", "--print-stats"}


def check_viewer_line(argv: list[str], cwd: Path, env: dict) -> str | None:
    """Why the viewer line ``argv`` would be refused before its window opens, or None: its
    flags parse, its values pass the same checks as at start-up, its FILE exists."""
    from archwalk.cli import build_parser
    from archwalk.commands import view
    from archwalk.errors import InputError

    saved = {k: os.environ.get(k) for k in ("ARCHWALK_CONFIG_DIR",)}
    os.environ["ARCHWALK_CONFIG_DIR"] = env["ARCHWALK_CONFIG_DIR"]
    try:
        args = build_parser(argv[1:]).parse_args(argv[1:])
        view.settings_from_args(args)
    except InputError as exc:
        return f"refused: {exc.one_line()}"
    except SystemExit as exc:
        return f"argument parsing exited {exc.code}"
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    if args.file is not None and not (cwd / args.file).is_file():
        return f"{args.file} does not exist in the docs folder (house.glb, model.obj, table.obj)"
    return None


def write_cad_obj(scene, path: Path) -> None:
    """The scene as a Z-up OBJ in centimetres (what SketchUp/3ds Max-style exports give)."""
    lines = ["# archwalk docs test: the sample house, Z up, centimetres"]
    base = 1
    for obj in scene.objects:
        if not obj.primitives:
            continue
        lines.append(f"o {obj.name}")
        for prim in obj.primitives:
            p = prim.positions.astype(np.float64) + scene.origin_m
            cad = np.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1) * 100.0   # (x, y, z) -> Z up
            lines.extend(f"v {x:.3f} {y:.3f} {z:.3f}" for x, y, z in cad)
            lines.extend(f"f {a + base} {b + base} {c + base}" for a, b, c in prim.indices)
            base += len(p)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


@pytest.fixture(scope="module")
def model_obj(tmp_path_factory) -> Path:
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    path = tmp_path_factory.mktemp("docs_models") / "model.obj"
    write_cad_obj(load_scene(REPO / "assets" / "house.glb", LoadOptions(use_cache=False)), path)
    return path


@pytest.fixture(scope="module")
def docs_cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("docs_cache")


def _commands_by_doc() -> list[tuple[str, list[Command]]]:
    by: dict[Path, list[Command]] = {}
    for c in all_commands():
        by.setdefault(c.doc, []).append(c)
    return [(str(d.relative_to(REPO)), cs) for d, cs in by.items()]


@pytest.mark.parametrize("doc,commands", _commands_by_doc(), ids=lambda v: v if isinstance(v, str) else "")
def test_doc_commands_run(doc, commands, tmp_path, model_obj, docs_cache, request):
    """Run the document's commands in order in one fresh folder (later commands may use what
    earlier ones wrote, e.g. a recording)."""
    import shutil

    shutil.copyfile(REPO / "assets" / "house.glb", tmp_path / "house.glb")
    shutil.copyfile(model_obj, tmp_path / "model.obj")
    (tmp_path / "table.obj").write_text(TABLE_OBJ, encoding="utf-8")
    (tmp_path / "table.mtl").write_text(TABLE_MTL, encoding="utf-8")
    base_env = dict(os.environ)
    base_env["PYTHONPATH"] = os.pathsep.join([str(REPO)] + (
        [base_env["PYTHONPATH"]] if base_env.get("PYTHONPATH") else []))
    for k in ("DISPLAY", "WAYLAND_DISPLAY", "ARCHWALK_DEBUG"):
        base_env.pop(k, None)
    base_env["ARCHWALK_CONFIG_DIR"] = str(tmp_path / "config")
    base_env["ARCHWALK_CACHE_DIR"] = str(docs_cache)
    base_env["ARCHWALK_SCREENSHOT_DIR"] = str(tmp_path / "screenshots")
    failures = []
    for cmd in commands:
        env_add, argv = split_command(cmd)
        env = dict(base_env)
        env.update(env_add)
        desktop = any(a in ("--install-desktop", "--uninstall-desktop") for a in argv)
        if desktop and sys.platform.startswith("linux"):
            # Writes a desktop entry, icons and MIME types: into this test's folder, never
            # into the real ~/.local/share or ~/.config.
            env["XDG_DATA_HOME"] = str(tmp_path / "xdg-data")
            env["XDG_CONFIG_HOME"] = str(tmp_path / "xdg-config")
        elif is_viewer(argv) and not any(a.split("=")[0] in SCRIPTING_FLAGS for a in argv):
            # A plain "open this model" line: it needs a person at the window.  Checked by
            # parsing it with the viewer's own parser and settings code, not by opening it
            # (the scripted viewer lines below do open the window, under Xvfb).
            problem = check_viewer_line(argv, tmp_path, env)
            if problem:
                failures.append(f"{doc}:{cmd.line}: {cmd.text!r}: {problem}")
            continue
        if is_viewer(argv) and not desktop:
            env["DISPLAY"] = request.getfixturevalue("xvfb_display")
            if not any(a.startswith(("--frames", "--replay")) for a in argv):
                argv = argv + ["--frames", "3"]
        proc = subprocess.run([sys.executable, "-m", "archwalk"] + argv[1:], cwd=tmp_path,
                              env=env, capture_output=True, text=True, timeout=COMMAND_TIMEOUT_S)
        if proc.returncode != cmd.expect_rc:
            failures.append(f"{doc}:{cmd.line}: {cmd.text!r} exited {proc.returncode}, "
                            f"expected {cmd.expect_rc}\n  stderr: {proc.stderr.strip()[-800:]}")
    assert not failures, "\n".join(failures)


def test_there_are_commands_to_check():
    cmds = all_commands()
    assert len(cmds) >= 10, f"only {len(cmds)} runnable commands found in the docs"
    for cmd in cmds:
        split_command(cmd)       # shell syntax and non-archwalk lines fail here, fast


def test_not_run_blocks_are_few_and_explained():
    marked = [b for d in doc_files() for b in parse_blocks(d) if not b.run]
    runnable = [b for d in doc_files() for b in parse_blocks(d) if b.run and b.lang in RUN_LANGS]
    assert len(marked) <= max(10, 2 * len(runnable) // 3), (
        f"{len(marked)} not-run blocks against {len(runnable)} runnable ones")


def _ci_test_command() -> str:
    lines = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        if line.strip() == "# The README's test command:":
            return lines[i + 1].strip()
    raise AssertionError(".ci/run has no line after \"# The README's test command:\"")


@pytest.mark.parametrize("name", ["README.md"])
def test_readme_starts_with_install_and_test_commands(name):
    path = REPO / name
    if not path.is_file():
        pytest.skip(f"{name} does not exist")
    blocks = parse_blocks(path)
    cmd_lines = [ln.strip() for b in blocks[:2] for ln in b.lines if ln.strip()]
    ci = _ci_test_command()
    assert ci in cmd_lines, (f"{name}: its first code blocks do not hold .ci/run's test "
                             f"command {ci!r} (found {cmd_lines})")
    assert any(ln.endswith("&& archwalk") for ln in cmd_lines), (
        f"{name}: the first code blocks should install and start the viewer (... && archwalk)")


def _image_links() -> list[tuple[Path, str]]:
    out = []
    for doc in doc_files():
        for m in re.finditer(r"!\[[^\]]*\]\(([^)\s]+)\)", doc.read_text(encoding="utf-8")):
            out.append((doc, m.group(1)))
    return out


def test_linked_images_exist_and_are_small():
    links = _image_links()
    missing = [f"{d.name}: {link}" for d, link in links
               if not link.startswith("http") and not (d.parent / link).is_file()]
    assert not missing, f"docs link images that do not exist: {missing}"
    total = sum(p.stat().st_size for p in (DOCS / "images").glob("**/*") if p.is_file()) \
        if (DOCS / "images").is_dir() else 0
    assert total < IMAGES_MAX_BYTES, f"docs/images holds {total} bytes (limit {IMAGES_MAX_BYTES})"


def test_relative_links_resolve():
    bad = []
    for doc in doc_files():
        for m in re.finditer(r"(?<!!)\[[^\]]*\]\(([^)\s#]+)(#[^)]*)?\)", doc.read_text(encoding="utf-8")):
            link = m.group(1)
            if re.match(r"[a-z]+:", link):
                continue
            if not (doc.parent / link).exists():
                bad.append(f"{doc.relative_to(REPO)}: {link}")
    assert not bad, f"broken relative links: {bad}"


def _settings_paths():
    from archwalk.settings import Settings

    for section in dataclasses.fields(Settings):
        for f in dataclasses.fields(section.default_factory()):
            yield section.name, f.name


def test_every_setting_is_documented():
    text = (DOCS / "user-guide.md").read_text(encoding="utf-8")
    missing = [f"{s}.{f}" for s, f in _settings_paths() if f"`{f}`" not in text]
    assert not missing, ("docs/user-guide.md does not document these settings fields "
                         f"(write each as `name` in the settings table): {missing}")


def test_every_render_pass_is_documented():
    from archwalk.render.context import create_offscreen_context
    from archwalk.render.renderer import Renderer

    ctx = create_offscreen_context()
    try:
        renderer = Renderer(ctx)
        names = [p.name for p in renderer.graph.passes]
        extra = getattr(renderer, "shadow_pass", None)     # owned outside the graph
        if extra is not None:
            names.append(extra.name)
        renderer.release()
    finally:
        ctx.release()
    text = (DOCS / "architecture.md").read_text(encoding="utf-8")
    missing = [n for n in names if f"`{n}`" not in text]
    assert not missing, (f"docs/architecture.md does not describe the passes {missing}; "
                         "regenerate the frame diagram with `python docs/make_images.py` and "
                         "describe them")


def _parser_flags(argv0: str) -> set[str]:
    from archwalk.cli import build_parser

    parser = build_parser([argv0] if argv0 else [])
    return {s for a in parser._actions for s in a.option_strings}


def test_documented_flags_exist():
    """Every ``--flag`` of a documented command exists in that command's parser (fast, and
    names the flag, where a failing command would only show its exit code)."""
    from archwalk.cli import SUBCOMMANDS

    flags = {name: _parser_flags(name) for name in SUBCOMMANDS}
    flags[""] = _parser_flags("")
    bad = []
    for cmd in all_commands():
        _, argv = split_command(cmd)
        sub = argv[1] if len(argv) > 1 and argv[1] in SUBCOMMANDS else ""
        for word in argv[1:]:
            if word.startswith("--"):
                name = word.split("=", 1)[0]
                if name not in flags[sub]:
                    bad.append(f"{cmd.doc.name}:{cmd.line}: archwalk {sub} {name}")
    assert not bad, f"flags that the commands do not have: {bad}"
