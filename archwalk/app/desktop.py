"""``archwalk --install-desktop`` / ``--uninstall-desktop``: a Linux desktop entry, an icon and
MIME types, so a double-click on a .glb/.gltf/.obj file in a file manager opens archwalk.

Files (under ``$XDG_DATA_HOME``, default ``~/.local/share``), following the freedesktop.org
Desktop Entry, Icon Theme and Shared MIME-info specifications:
* ``applications/archwalk.desktop`` — ``Exec=<this python> -m archwalk --gui %f`` so it runs
  this installation whatever PATH the desktop session has, and a file that cannot be opened
  shows its error in the window (no terminal shows stderr);
* ``icons/hicolor/<N>x<N>/apps/archwalk.png`` for N in `ICON_SIZES`, drawn here with Pillow;
* ``mime/packages/archwalk.xml`` — glTF (model/gltf+json, model/gltf-binary) and OBJ
  (model/obj) with their file name globs.
Afterwards ``update-mime-database``, ``update-desktop-database`` and ``xdg-mime default`` are run
when they exist (their failures are reported, not fatal).  Windows and macOS: see README.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

APP_ID = "archwalk"
ICON_SIZES = (48, 128, 256)
MIME_TYPES = {
    "model/gltf-binary": ("glTF binary model", "*.glb"),
    "model/gltf+json": ("glTF model", "*.gltf"),
    "model/obj": ("Wavefront OBJ model", "*.obj"),
}


def data_home() -> Path:
    """``$XDG_DATA_HOME`` or ``~/.local/share``."""
    env = os.environ.get("XDG_DATA_HOME")
    return Path(env) if env else Path.home() / ".local" / "share"


def installed_paths(base: Path | None = None) -> list[Path]:
    """Every file `install` writes."""
    base = base or data_home()
    return ([base / "applications" / f"{APP_ID}.desktop", base / "mime" / "packages" / f"{APP_ID}.xml"]
            + [base / "icons" / "hicolor" / f"{n}x{n}" / "apps" / f"{APP_ID}.png" for n in ICON_SIZES])


def draw_icon(size: int):
    """A house with a door and a sun, as an RGBA Pillow image of ``size`` x ``size`` pixels."""
    from PIL import Image, ImageDraw

    img = Image.new("RGBA", (size, size), (0, 0, 0, 0))
    d = ImageDraw.Draw(img)
    s = size / 64.0
    d.rounded_rectangle([2 * s, 2 * s, 62 * s, 62 * s], radius=10 * s, fill=(70, 130, 200, 255))
    d.ellipse([40 * s, 8 * s, 56 * s, 24 * s], fill=(255, 210, 80, 255))
    d.polygon([(10 * s, 32 * s), (32 * s, 12 * s), (54 * s, 32 * s)], fill=(180, 60, 50, 255))
    d.rectangle([15 * s, 32 * s, 49 * s, 56 * s], fill=(240, 235, 225, 255))
    d.rectangle([28 * s, 40 * s, 36 * s, 56 * s], fill=(110, 80, 60, 255))
    d.rectangle([18 * s, 36 * s, 25 * s, 43 * s], fill=(150, 200, 240, 255))
    d.rectangle([39 * s, 36 * s, 46 * s, 43 * s], fill=(150, 200, 240, 255))
    return img


def desktop_entry(python: str | None = None) -> str:
    python = python or sys.executable
    mimes = ";".join(MIME_TYPES) + ";"
    return (
        "[Desktop Entry]\n"
        "Type=Application\n"
        "Version=1.0\n"
        "Name=archwalk\n"
        "GenericName=Architecture walkthrough\n"
        "Comment=Walk through an architectural model (glTF, OBJ) in first person\n"
        f"Exec=\"{python}\" -m archwalk --gui %f\n"
        f"Icon={APP_ID}\n"
        "Terminal=false\n"
        "Categories=Graphics;3DGraphics;Viewer;\n"
        f"MimeType={mimes}\n"
        "StartupNotify=true\n"
    )


def mime_xml() -> str:
    parts = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<mime-info xmlns="http://www.freedesktop.org/standards/shared-mime-info">']
    for mime, (comment, glob) in MIME_TYPES.items():
        parts += [f'  <mime-type type="{mime}">', f"    <comment>{comment}</comment>",
                  f'    <glob pattern="{glob}"/>', "  </mime-type>"]
    parts.append("</mime-info>")
    return "\n".join(parts) + "\n"


def _run(cmd: list[str], out) -> None:
    if shutil.which(cmd[0]) is None:
        return
    try:
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        print(f"archwalk: warning: {cmd[0]} failed: {exc}", file=sys.stderr)
        return
    if result.returncode != 0:
        print(f"archwalk: warning: {' '.join(cmd)} exited with {result.returncode}: "
              f"{result.stderr.strip()[:200]}", file=sys.stderr)
    else:
        print(f"ran {' '.join(cmd)}", file=out)


def _refresh(base: Path, out, set_default: bool) -> None:
    _run(["update-mime-database", str(base / "mime")], out)
    _run(["update-desktop-database", str(base / "applications")], out)
    if set_default:
        _run(["xdg-mime", "default", f"{APP_ID}.desktop", *MIME_TYPES], out)


def install(out=None) -> list[Path]:
    """Write the desktop entry, icons and MIME types; returns the files written."""
    from archwalk.errors import InputError

    out = out or sys.stdout
    base = data_home()
    files = installed_paths(base)
    try:
        files[0].parent.mkdir(parents=True, exist_ok=True)
        files[0].write_text(desktop_entry(), encoding="utf-8")
        files[1].parent.mkdir(parents=True, exist_ok=True)
        files[1].write_text(mime_xml(), encoding="utf-8")
        for size, path in zip(ICON_SIZES, files[2:]):
            path.parent.mkdir(parents=True, exist_ok=True)
            draw_icon(size).save(path)
    except OSError as exc:
        raise InputError(str(base), f"cannot write the desktop files: {exc.strerror or exc}")
    for path in files:
        print(f"wrote {path}", file=out)
    _refresh(base, out, set_default=True)
    return files


def uninstall(out=None) -> list[Path]:
    """Remove what `install` wrote (missing files are fine); returns the files removed."""
    out = out or sys.stdout
    base = data_home()
    removed = []
    for path in installed_paths(base):
        try:
            path.unlink()
            removed.append(path)
            print(f"removed {path}", file=out)
        except FileNotFoundError:
            continue
        except OSError as exc:
            print(f"archwalk: warning: cannot remove {path}: {exc.strerror}", file=sys.stderr)
    _refresh(base, out, set_default=False)
    return removed
