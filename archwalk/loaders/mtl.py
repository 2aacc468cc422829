"""Reading Wavefront MTL material libraries into `archwalk.scene.Material`.

MTL colours (Kd) are display values, treated as sRGB and converted to linear.  Blender's exporter
writes ``Ka 1 1 1`` on every material and textured materials with ``map_Kd`` but no ``Kd``:
Ka is ignored and a texture without Kd gets a white base colour, so the image is neither washed
out nor darkened.  Transparency: ``d`` < 1 (or ``Tr`` > 0 without ``d``) -> BLEND with that alpha
(Blender glass is ``d 0.25``, ``illum 9``).  ``map_d`` becomes the texture's alpha (MASK).
Emission: ``Ke`` (display values like Kd, sRGB-decoded; above 1 — Blender writes colour x
strength — the same curve continued) and ``map_Ke`` (alone: Ke white, as map_Kd without Kd).

File references (mtllib, map_Kd) are resolved by `resolve_asset_path`, which copes with what
exporters on other machines write: Windows absolute paths, backslashes, wrong case, quotes, %20.
"""

from __future__ import annotations

import math
import os
import re
import urllib.parse
from dataclasses import dataclass, field

import numpy as np

from archwalk.loaders.images import TextureError, read_texture_file
from archwalk.scene import AlphaMode, Material, Texture

DEFAULT_GREY = (0.8, 0.8, 0.8, 1.0)  # linear; what a face without a usable material gets
MAX_MTL_BYTES = 256 * 1024 * 1024

# Options that may precede a texture file name, with their number of arguments (MTL spec).
# -o, -s, -t take 1 to 3 numbers; the others a fixed count.
_FIXED_ARGS = {
    "-blendu": 1, "-blendv": 1, "-boost": 1, "-mm": 2, "-texres": 1, "-clamp": 1,
    "-bm": 1, "-imfchan": 1, "-type": 1, "-cc": 1,
}
_VECTOR_ARGS = ("-o", "-s", "-t")
_URL = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]+://")


@dataclass
class TextureRef:
    """A texture statement: the file name as written and its options."""

    file: str
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)   # -s: uv' = uv * scale + offset
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # -o
    clamp: bool = False
    options: dict[str, list[str]] = field(default_factory=dict)


@dataclass
class MtlRecord:
    """One ``newmtl`` block as written (colours still sRGB-ish display values)."""

    name: str
    kd: tuple[float, float, float] | None = None
    ka: tuple[float, float, float] | None = None
    ks: tuple[float, float, float] | None = None
    ns: float | None = None
    d: float | None = None
    tr: float | None = None
    illum: int | None = None
    roughness: float | None = None  # Pr (PBR extension)
    metallic: float | None = None   # Pm
    ke: tuple[float, float, float] | None = None   # emission
    map_kd: TextureRef | None = None
    map_d: TextureRef | None = None
    map_ke: TextureRef | None = None


def is_url(reference: str) -> bool:
    """True for ``http://...``, ``file://...`` and the like (never read: a model must not make the
    viewer fetch things)."""
    return bool(_URL.match(reference.strip().strip("\"'")))


def srgb_to_linear(value: float) -> float:
    """sRGB-encoded [0, 1] -> linear [0, 1] (IEC 61966-2-1); out-of-range values are clamped
    and NaN becomes 0, so a broken file never makes a NaN colour."""
    c = float(value)
    if math.isnan(c):
        return 0.0
    c = min(max(c, 0.0), 1.0)
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def _match_case_insensitive(base: str, parts: list[str]) -> str | None:
    """Walk ``parts`` below directory ``base``, matching each name exactly or else ignoring case
    (models made on Windows/macOS refer to ``Wood.JPG`` when the file is ``wood.jpg``)."""
    current = base
    for part in parts:
        if part in ("", "."):
            continue
        if part == "..":
            current = os.path.dirname(current)
            continue
        exact = os.path.join(current, part)
        if os.path.exists(exact):
            current = exact
            continue
        try:
            entries = os.listdir(current)
        except OSError:
            return None
        lowered = part.lower()
        found = next((e for e in sorted(entries) if e.lower() == lowered), None)
        if found is None:
            return None
        current = os.path.join(current, found)
    return current


def resolve_asset_path(reference: str, model_dir: str) -> str | None:
    """Find the file an MTL/OBJ ``reference`` means, relative to ``model_dir`` (the directory of
    the file that names it).  Returns an absolute path to an existing file, or None.

    Handles relative paths, backslashes, Windows absolute paths (``C:\\Users\\me\\tex\\wood.jpg``:
    tried as ``model_dir/Users/me/tex/wood.jpg`` ... ``model_dir/tex/wood.jpg``,
    ``model_dir/wood.jpg``), POSIX absolute paths from another machine (same tails), case
    differences, surrounding quotes and URL-encoding (``%20``).  URLs give None.
    """
    ref = reference.strip()
    if len(ref) >= 2 and ref[0] == ref[-1] and ref[0] in "\"'":
        ref = ref[1:-1].strip()
    if not ref or is_url(ref) or "\x00" in ref:
        return None
    model_dir = os.path.abspath(model_dir or ".")
    spellings = [ref]
    if "%" in ref:
        decoded = urllib.parse.unquote(ref)
        if decoded != ref:
            spellings.append(decoded)
    for spelling in spellings:
        found = _resolve_one(spelling, model_dir)
        if found is not None:
            return found
    return None


def _resolve_one(ref: str, model_dir: str) -> str | None:
    unified = ref.replace("\\", "/")
    drive = re.match(r"^[A-Za-z]:/*", unified)
    if drive:
        is_absolute = True
        unified = unified[drive.end():]
    else:
        is_absolute = unified.startswith("/")
    candidates = []
    if os.path.isabs(ref):
        candidates.append(ref)  # a real absolute path on this machine
    if is_absolute and not drive:
        candidates.append(unified)
    elif not is_absolute:
        candidates.append(os.path.normpath(os.path.join(model_dir, unified)))
    for path in candidates:
        if os.path.isfile(path):
            return os.path.abspath(path)
    parts = [p for p in unified.split("/") if p not in ("", ".")]
    if not parts:
        return None
    # The written path below the model's directory, then every shorter tail of it down to the
    # bare file name; each component matched ignoring case if the exact name is not there.
    tails = [parts] + [parts[i:] for i in range(1, len(parts)) if ".." not in parts[i:]]
    for tail in tails:
        found = _match_case_insensitive(model_dir, tail)
        if found is not None and os.path.isfile(found):
            return os.path.abspath(found)
    return None


def _floats(tokens: list[str], count: int, where: str) -> tuple[float, ...]:
    values = []
    for tok in tokens[:count]:
        try:
            values.append(float(tok))
        except ValueError:
            raise ValueError(f"{where}: '{tok}' is not a number") from None
    if not values:
        raise ValueError(f"{where}: a number is missing")
    while len(values) < count:  # "Kd 0.5" means grey 0.5 (spec: g and b default to r)
        values.append(values[0])
    return tuple(values)


def parse_texture_statement(rest: str) -> TextureRef | None:
    """Split ``[-option args ...] file name`` into options and the file name (the rest of the
    line after the options, so names may contain spaces).  None when no file name is left."""
    spans = [(m.group(), m.start()) for m in re.finditer(r"\S+", rest)]
    ref = TextureRef(file="")
    i = 0
    while i < len(spans):
        tok = spans[i][0].lower()
        if tok in _FIXED_ARGS:
            n = _FIXED_ARGS[tok]
            args = [s for s, _ in spans[i + 1:i + 1 + n]]
            ref.options[tok] = args
            if tok == "-clamp" and args:
                ref.clamp = args[0].lower() == "on"
            i += 1 + n
            continue
        if tok in _VECTOR_ARGS:
            args = []
            j = i + 1
            while j < len(spans) and len(args) < 3:
                try:
                    args.append(float(spans[j][0]))
                except ValueError:
                    break
                j += 1
            ref.options[tok] = [str(a) for a in args]
            if args:
                default = 1.0 if tok == "-s" else 0.0
                vec = tuple(args + [default] * (3 - len(args)))
                if tok == "-s":
                    ref.scale = vec  # type: ignore[assignment]
                elif tok == "-o":
                    ref.offset = vec  # type: ignore[assignment]
            i = j
            continue
        break
    if i >= len(spans):
        return None
    ref.file = rest[spans[i][1]:].strip()
    return ref


def parse_mtl(text: str) -> tuple[dict[str, MtlRecord], list[str]]:
    """Parse MTL text.  Returns (records by name, problems as 'line N: ...' strings).
    Unknown statements are ignored (MTL has many renderer-specific ones)."""
    records: dict[str, MtlRecord] = {}
    problems: list[str] = []
    current: MtlRecord | None = None
    lines = text.replace("\\\r\n", " ").replace("\\\n", " ").splitlines()
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split(None, 1)
        key = parts[0].lower()
        rest = parts[1].strip() if len(parts) > 1 else ""
        if key == "newmtl":
            current = MtlRecord(name=rest or "unnamed")
            records[current.name] = current  # a repeated name: the last definition wins
            continue
        if current is None:
            continue
        tokens = rest.split()
        try:
            if key in ("kd", "ka", "ks", "ke"):
                if tokens and tokens[0].lower() in ("spectral", "xyz"):
                    continue  # not used by exporters we know; keep the defaults
                setattr(current, key, _floats(tokens, 3, key))
            elif key == "ns":
                current.ns = _floats(tokens, 1, key)[0]
            elif key == "d":
                # "d -halo 0.5" is the only option of d
                current.d = _floats([t for t in tokens if t.lower() != "-halo"], 1, key)[0]
            elif key == "tr":
                current.tr = _floats(tokens, 1, key)[0]
            elif key == "illum":
                current.illum = int(_floats(tokens, 1, key)[0])
            elif key == "pr":
                current.roughness = _floats(tokens, 1, key)[0]
            elif key == "pm":
                current.metallic = _floats(tokens, 1, key)[0]
            elif key in ("map_kd", "map_d", "map_ke"):
                ref = parse_texture_statement(rest)
                if ref is None:
                    problems.append(f"line {number}: {parts[0]} has no file name")
                else:
                    setattr(current, key, ref)
        except ValueError as exc:
            problems.append(f"line {number}: {exc}")
    return records, problems


def read_mtl(path: str) -> tuple[dict[str, MtlRecord], list[str]]:
    """Read an MTL file: (records by name, problems).  Raises OSError (missing/unreadable) or
    ValueError (too big, not text)."""
    size = os.path.getsize(path)
    if size > MAX_MTL_BYTES:
        raise ValueError(f"material library is {size} bytes")
    with open(path, "rb") as fh:
        data = fh.read()
    if b"\x00" in data:
        raise ValueError("not a text file")
    return parse_mtl(data.decode("utf-8", errors="replace"))


def _alpha(rec: MtlRecord, warnings: list[str], where: str) -> float:
    if rec.d is not None:
        alpha, source = rec.d, f"d {rec.d:g}"
    elif rec.tr is not None:
        alpha, source = 1.0 - rec.tr, f"Tr {rec.tr:g}"
    else:
        return 1.0
    if not math.isfinite(alpha):
        return 1.0
    alpha = min(max(alpha, 0.0), 1.0)
    if alpha <= 0.0:
        # Some exporters write d 0 / Tr 1 for opaque; an invisible material is never meant.
        warnings.append(f"{where}: material '{rec.name}' has {source} (invisible); shown opaque")
        return 1.0
    return alpha


class TextureLoader:
    """Reads each texture file once (several materials often share one image) and records it as
    a dependency; failures are remembered as their reason."""

    def __init__(self, dependencies: list[str]):
        self._cache: dict[str, Texture | str] = {}
        self._dependencies = dependencies

    def load(self, reference: str, dirs: list[str]) -> tuple[Texture | None, str | None]:
        """(texture, None) or (None, reason)."""
        if is_url(reference):
            return None, "texture URLs are not fetched"
        path = None
        for d in dirs:
            path = resolve_asset_path(reference, d)
            if path:
                break
        if path is None:
            return None, "file not found"
        if path not in self._cache:
            if path not in self._dependencies:
                self._dependencies.append(path)
            try:
                self._cache[path] = read_texture_file(path)
            except TextureError as exc:
                self._cache[path] = str(exc)
        got = self._cache[path]
        return (got, None) if isinstance(got, Texture) else (None, got)


def _with_alpha_mask(color: Texture | None, mask: Texture) -> Texture:
    """Put ``mask``'s coverage (its alpha if it has one, else its luminance) into the alpha of
    ``color`` (or of a white image when there is no colour texture)."""
    from PIL import Image

    m = mask.rgba
    coverage = m[..., 3] if np.any(m[..., 3] < 255) else np.round(
        m[..., :3].astype(np.float32) @ np.array([0.2126, 0.7152, 0.0722], np.float32)
    ).clip(0, 255).astype(np.uint8)
    if color is None:
        rgba = np.full(m.shape[:2] + (4,), 255, dtype=np.uint8)
    else:
        rgba = color.rgba.copy()
        if coverage.shape != rgba.shape[:2]:
            h, w = rgba.shape[:2]
            coverage = np.array(Image.fromarray(coverage).resize((w, h), Image.BILINEAR))
    rgba[..., 3] = coverage
    name = color.name if color is not None else mask.name
    return Texture(name=name, rgba=np.ascontiguousarray(rgba),
                   source_path=color.source_path if color is not None else mask.source_path)


def build_material(rec: MtlRecord, texture_dirs: list[str], textures: TextureLoader,
                   warnings: list[str], where: str) -> Material:
    """Turn an MTL record into a Material (linear colours); texture problems become warnings
    (``where`` names the MTL file in them) and the material falls back to its base colour."""
    alpha = _alpha(rec, warnings, where)
    if rec.kd is not None:
        rgb = tuple(srgb_to_linear(c) for c in rec.kd)
    elif rec.map_kd is not None:
        rgb = (1.0, 1.0, 1.0)  # Blender: textured, no Kd -> the image as it is
    else:
        rgb = DEFAULT_GREY[:3]
    mat = Material(name=rec.name, double_sided=True)
    # OBJ has no back-face convention; architecture exported as single planes must show from
    # both sides (Blender's glTF exporter marks every material double-sided for the same reason).
    if rec.roughness is not None and math.isfinite(rec.roughness):
        mat.roughness = min(max(rec.roughness, 0.0), 1.0)
    elif rec.ns is not None and math.isfinite(rec.ns):
        # Blender's exporter writes Ns = (1 - roughness)^2 * 1000; invert it.
        mat.roughness = 1.0 - math.sqrt(min(max(rec.ns, 0.0), 1000.0) / 1000.0)
    if rec.metallic is not None and math.isfinite(rec.metallic):
        mat.metallic = min(max(rec.metallic, 0.0), 1.0)

    color_tex = None
    if rec.map_kd is not None:
        color_tex, reason = textures.load(rec.map_kd.file, texture_dirs)
        if color_tex is None:
            warnings.append(f"texture '{rec.map_kd.file}' of material '{rec.name}': {reason}; "
                            "using the base colour")
            mat.missing_texture = rec.map_kd.file
            if rec.kd is None:
                rgb = DEFAULT_GREY[:3]  # white was only meant to leave the image untinted
    if rec.map_d is not None:
        mask, reason = textures.load(rec.map_d.file, texture_dirs)
        if mask is None:
            warnings.append(f"alpha texture '{rec.map_d.file}' of material '{rec.name}': "
                            f"{reason}; ignored")
        else:
            color_tex = _with_alpha_mask(color_tex, mask)
            if alpha >= 1.0:
                mat.alpha_mode = AlphaMode.MASK
    mat.base_color = (float(rgb[0]), float(rgb[1]), float(rgb[2]), float(alpha))
    mat.base_color_texture = color_tex
    if alpha < 1.0:
        mat.alpha_mode = AlphaMode.BLEND
    _add_emission(mat, rec, texture_dirs, textures, warnings, where)
    return mat


def emission_to_linear(value: float) -> float:
    """A Ke component (a display value, >= 0, may exceed 1) -> linear: the sRGB curve,
    continued above 1 (it is monotonic), so Ke 1 is linear 1 and Ke 2 is brighter still."""
    c = float(value)
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def _add_emission(mat: Material, rec: MtlRecord, texture_dirs: list[str],
                  textures: TextureLoader, warnings: list[str], where: str) -> None:
    """``Ke`` and ``map_Ke`` into ``mat.emissive_rgb`` / ``emissive_texture``."""
    if rec.ke is not None:
        if all(math.isfinite(c) and c >= 0 for c in rec.ke):
            mat.emissive_rgb = tuple(emission_to_linear(c) for c in rec.ke)
        else:
            written = " ".join(f"{c:g}" for c in rec.ke)
            warnings.append(f"{where}: material '{rec.name}' has Ke {written} (emission must "
                            "be finite and >= 0); no emission")
            return
    if rec.map_ke is None:
        return
    texture, reason = textures.load(rec.map_ke.file, texture_dirs)
    if texture is None:
        warnings.append(f"emission texture '{rec.map_ke.file}' of material '{rec.name}': "
                        f"{reason}; ignored")
        return
    # one set of uvs per face: map_Ke must be placed as map_Kd is (its -s / -o) when both exist
    base = rec.map_kd if mat.base_color_texture is not None else None
    if base is not None and (base.scale, base.offset) != (rec.map_ke.scale, rec.map_ke.offset):
        warnings.append(f"emission texture '{rec.map_ke.file}' of material '{rec.name}': its "
                        "-s / -o differ from map_Kd's; ignored")
        return
    if rec.ke is None:
        mat.emissive_rgb = (1.0, 1.0, 1.0)  # the image as it is (as map_Kd without Kd)
    mat.emissive_texture = texture


def fallback_material(name: str) -> Material:
    """The grey material for faces whose material is missing."""
    return Material(name=name, base_color=DEFAULT_GREY, double_sided=True)
