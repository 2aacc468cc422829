"""MTL parsing, material building and asset path resolution (archwalk.loaders.mtl)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from archwalk.loaders import mtl
from archwalk.scene import AlphaMode


def build(tmp_path, text, name=None):
    records, problems = mtl.parse_mtl(text)
    rec = records[name] if name else next(iter(records.values()))
    warnings: list[str] = []
    deps: list[str] = []
    mat = mtl.build_material(rec, [str(tmp_path)], mtl.TextureLoader(deps), warnings, "t.mtl")
    return mat, warnings, deps, problems


def png(path, size=(4, 4), color=(255, 0, 0, 255)):
    from PIL import Image

    os.makedirs(os.path.dirname(path), exist_ok=True)
    Image.new("RGBA", size, color).save(path)
    return path


# ---- resolve_asset_path -------------------------------------------------------------------------

@pytest.fixture
def model_dir(tmp_path):
    png(str(tmp_path / "wood.jpg.png"))  # a decoy with a longer name
    for rel in ("wood.jpg", "tex/brick.png", "Textures/Stone.PNG", "my tex/roof tile.png"):
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"x")
    return tmp_path


@pytest.mark.parametrize("reference, expected", [
    ("wood.jpg", "wood.jpg"),
    ("tex/brick.png", "tex/brick.png"),
    ("tex\\brick.png", "tex/brick.png"),
    (".\\tex\\brick.png", "tex/brick.png"),
    ("C:\\Users\\arch\\Desktop\\house\\wood.jpg", "wood.jpg"),          # next to the model
    ("C:\\Users\\arch\\project\\tex\\brick.png", "tex/brick.png"),     # relative tail
    ("D:/work/tex/brick.png", "tex/brick.png"),
    ("/home/someone/else/wood.jpg", "wood.jpg"),                        # POSIX, other machine
    ("/home/someone/tex/brick.png", "tex/brick.png"),
    ("WOOD.JPG", "wood.jpg"),                                           # case differences
    ("textures/stone.png", "Textures/Stone.PNG"),
    ("C:\\x\\TEXTURES\\STONE.png", "Textures/Stone.PNG"),
    ('"wood.jpg"', "wood.jpg"),                                         # quotes
    ("'tex/brick.png'", "tex/brick.png"),
    ("my%20tex/roof%20tile.png", "my tex/roof tile.png"),               # URL-encoded
    ("my tex/roof tile.png", "my tex/roof tile.png"),                   # real spaces
])
def test_resolve_asset_path_finds(model_dir, reference, expected):
    found = mtl.resolve_asset_path(reference, str(model_dir))
    assert found == os.path.abspath(model_dir / expected)


@pytest.mark.parametrize("reference", [
    "missing.jpg", "C:\\Users\\arch\\missing.png", "http://example.com/wood.jpg",
    "file:///tmp/wood.jpg", "", '""', "tex",  # a directory is not a texture
])
def test_resolve_asset_path_refuses(model_dir, reference):
    assert mtl.resolve_asset_path(reference, str(model_dir)) is None


def test_resolve_existing_absolute_and_parent_relative(tmp_path):
    tex = png(str(tmp_path / "shared" / "t.png"))
    sub = tmp_path / "models"
    sub.mkdir()
    assert mtl.resolve_asset_path(tex, str(sub)) == tex
    assert mtl.resolve_asset_path("../shared/t.png", str(sub)) == tex
    assert mtl.resolve_asset_path("..\\shared\\T.PNG", str(sub)) == tex


# ---- texture statements -------------------------------------------------------------------------

@pytest.mark.parametrize("rest, file, scale, offset", [
    ("wood.jpg", "wood.jpg", (1, 1, 1), (0, 0, 0)),
    ("-s 2 3 1 wood.jpg", "wood.jpg", (2, 3, 1), (0, 0, 0)),
    ("-o 0.5 0.25 -s 4 wood.jpg", "wood.jpg", (4, 1, 1), (0.5, 0.25, 0)),
    ("-bm 0.3 -clamp on -blendu off -blendv on my wood  grain.jpg", "my wood  grain.jpg",
     (1, 1, 1), (0, 0, 0)),
    ("-mm 0 1 -texres 512 -imfchan r -type sphere -cc on -boost 2 -t 1 1 t.png", "t.png",
     (1, 1, 1), (0, 0, 0)),
    ("-s 1 1 1 C:\\My Textures\\wood.jpg", "C:\\My Textures\\wood.jpg", (1, 1, 1), (0, 0, 0)),
])
def test_texture_statement_options(rest, file, scale, offset):
    ref = mtl.parse_texture_statement(rest)
    assert ref.file == file
    assert ref.scale == pytest.approx(scale) and ref.offset == pytest.approx(offset)


def test_texture_statement_clamp_and_no_file():
    assert mtl.parse_texture_statement("-clamp on a.png").clamp is True
    assert mtl.parse_texture_statement("-s 1 2 3") is None


# ---- materials ----------------------------------------------------------------------------------

def test_blender_textured_material_is_white_and_ignores_ka(tmp_path):
    png(str(tmp_path / "wood.png"), color=(10, 200, 30, 255))
    text = ("# Blender 3.4 MTL File\nnewmtl Wood\nNs 250.000000\nKa 1.000000 1.000000 1.000000\n"
            "Ks 0.500000 0.500000 0.500000\nKe 0 0 0\nNi 1.45\nd 1.000000\nillum 2\n"
            "map_Kd wood.png\n")
    mat, warnings, deps, problems = build(tmp_path, text)
    assert mat.base_color == pytest.approx((1.0, 1.0, 1.0, 1.0))
    assert mat.alpha_mode == AlphaMode.OPAQUE
    assert mat.base_color_texture is not None
    assert tuple(mat.base_color_texture.rgba[0, 0]) == (10, 200, 30, 255)
    assert mat.roughness == pytest.approx(1 - np.sqrt(0.25))  # Blender: Ns = (1 - r)^2 * 1000
    assert warnings == [] and problems == []
    assert deps == [str(tmp_path / "wood.png")]


def test_kd_is_converted_from_srgb_and_ka_is_ignored(tmp_path):
    mat, *_ = build(tmp_path, "newmtl a\nKa 1 1 1\nKd 0.5 0.0 1.0\n")
    assert mat.base_color[:3] == pytest.approx((0.21404, 0.0, 1.0), abs=1e-4)
    grey, *_ = build(tmp_path, "newmtl g\nKa 1 1 1\n")
    assert grey.base_color == pytest.approx((0.8, 0.8, 0.8, 1.0))
    single, *_ = build(tmp_path, "newmtl s\nKd 0.5\n")  # one value: grey
    assert single.base_color[:3] == pytest.approx((0.21404,) * 3, abs=1e-4)


def test_glass_and_transparency(tmp_path):
    glass, *_ = build(tmp_path, "newmtl Glass\nKd 0.8 0.8 0.8\nd 0.250000\nillum 9\n")
    assert glass.alpha_mode == AlphaMode.BLEND and glass.base_color[3] == pytest.approx(0.25)
    tr, *_ = build(tmp_path, "newmtl t\nTr 0.3\n")
    assert tr.alpha_mode == AlphaMode.BLEND and tr.base_color[3] == pytest.approx(0.7)
    both, *_ = build(tmp_path, "newmtl b\nd 0.6\nTr 0.9\n")  # d wins
    assert both.base_color[3] == pytest.approx(0.6)
    opaque, *_ = build(tmp_path, "newmtl o\nd 1\nillum 9\n")
    assert opaque.alpha_mode == AlphaMode.OPAQUE and opaque.base_color[3] == 1.0
    invisible, warnings, *_ = build(tmp_path, "newmtl i\nTr 1\n")
    assert invisible.alpha_mode == AlphaMode.OPAQUE and warnings


def test_missing_texture_falls_back_with_a_warning(tmp_path):
    mat, warnings, deps, _ = build(tmp_path, "newmtl m\nmap_Kd -s 2 2 2 gone/brick.jpg\n")
    assert mat.base_color_texture is None and mat.missing_texture == "gone/brick.jpg"
    assert mat.base_color[:3] == pytest.approx((0.8, 0.8, 0.8))
    assert len(warnings) == 1 and "gone/brick.jpg" in warnings[0] and "not found" in warnings[0]
    with_kd, *_ = build(tmp_path, "newmtl m\nKd 1 0 0\nmap_Kd gone.jpg\n")
    assert with_kd.base_color[:3] == pytest.approx((1.0, 0.0, 0.0))
    url, warnings, *_ = build(tmp_path, "newmtl u\nmap_Kd https://example.com/a.png\n")
    assert url.missing_texture and "URL" in warnings[0]


def test_undecodable_texture_is_a_warning(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"\x89PNG not really")
    mat, warnings, deps, _ = build(tmp_path, "newmtl m\nmap_Kd bad.png\n")
    assert mat.base_color_texture is None and mat.missing_texture == "bad.png"
    assert "bad.png" in warnings[0] and "not a readable image" in warnings[0]
    assert deps == [str(tmp_path / "bad.png")]


def test_map_d_becomes_an_alpha_mask(tmp_path):
    png(str(tmp_path / "leaf.png"), size=(4, 4), color=(0, 255, 0, 255))
    from PIL import Image

    mask = np.zeros((2, 2), np.uint8)
    mask[0, 0] = 255
    Image.fromarray(mask, "L").save(tmp_path / "leaf_alpha.png")
    mat, warnings, *_ = build(tmp_path, "newmtl leaf\nmap_Kd leaf.png\nmap_d leaf_alpha.png\n")
    assert mat.alpha_mode == AlphaMode.MASK and warnings == []
    alpha = mat.base_color_texture.rgba[..., 3]
    assert alpha.shape == (4, 4) and alpha[0, 0] > 200 and alpha[3, 3] < 50
    assert tuple(mat.base_color_texture.rgba[3, 3, :3]) == (0, 255, 0)


def test_bad_numbers_are_problems_not_crashes(tmp_path):
    records, problems = mtl.parse_mtl("Kd 1 1 1\nnewmtl a\nKd red green blue\nNs\nd 0.5\n"
                                      "map_Kd\nnewmtl b\nnewmtl a\nKd 0 1 0\n")
    assert set(records) == {"a", "b"}
    assert records["a"].kd == (0.0, 1.0, 0.0)  # redefined: the last wins
    assert len(problems) == 3 and problems[0].startswith("line 3")


def test_read_mtl_refuses_binary(tmp_path):
    path = tmp_path / "x.mtl"
    path.write_bytes(b"newmtl a\x00\x01")
    with pytest.raises(ValueError):
        mtl.read_mtl(str(path))


def test_srgb_to_linear_reference_points():
    assert mtl.srgb_to_linear(0.0) == 0.0 and mtl.srgb_to_linear(1.0) == pytest.approx(1.0)
    assert mtl.srgb_to_linear(0.04045) == pytest.approx(0.04045 / 12.92)
    assert mtl.srgb_to_linear(0.5) == pytest.approx(0.214041, abs=1e-6)
    assert mtl.srgb_to_linear(float("nan")) == 0.0 and mtl.srgb_to_linear(7.0) == 1.0
