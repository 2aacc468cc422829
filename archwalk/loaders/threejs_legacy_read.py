"""Entry point of the three.js legacy JSON reader: which documents are legacy, and the model
(`archwalk.loaders.threejs_legacy`) or scene (`archwalk.loaders.threejs_legacy_scene`) reader
each goes to.  `archwalk.loaders.threejs` calls `is_legacy` and `read_document` on every
parsed JSON document."""

from __future__ import annotations

import math
import os

import numpy as np

from archwalk.errors import InputError
from archwalk.loaders.raw import Progress, RawObject, RawScene
from archwalk.loaders.threejs_legacy import FORMAT, check_vertex_budget, parse_model, place_model
from archwalk.loaders.threejs_legacy_materials import LegacyContext
from archwalk.loaders.threejs_legacy_scene import read_scene


def is_legacy(doc) -> bool:
    """True for a format 3.x model or scene document (``metadata.formatVersion`` or
    ``metadata.type == "scene"``), or a bare model (``vertices`` and ``faces``, no metadata)."""
    if not isinstance(doc, dict):
        return False
    meta = doc.get("metadata")
    if isinstance(meta, dict):
        return "formatVersion" in meta or meta.get("type") == "scene"
    return meta is None and "vertices" in doc and "faces" in doc


def read_document(path: str, doc: dict, progress: Progress = None) -> RawScene:
    """A parsed legacy document (see `is_legacy`) -> `RawScene` (units unknown, +Y up)."""
    meta = doc.get("metadata") if isinstance(doc.get("metadata"), dict) else {}
    version = meta.get("formatVersion")
    if version is not None and (not isinstance(version, (int, float)) or isinstance(version, bool)
                                or not math.isfinite(version) or int(version) != 3):
        raise InputError(path, f"not a three.js JSON format 3 file: formatVersion is {version!r} "
                         "(format 4 files have metadata.version instead)")
    context = LegacyContext(path)
    if meta.get("type") == "scene" or "objects" in doc:
        objects = read_scene(context, doc, progress)
    else:
        model = parse_model(context, doc, "model")
        refs = [context.material(spec, i, "") for i, spec in enumerate(model.material_specs)]
        check_vertex_budget(context, len(model.soup.vertex) * 3)
        name = os.path.splitext(os.path.basename(path))[0] or "model"
        objects = [RawObject(name, place_model(context, model, refs, None, np.eye(4)))]
    return RawScene(objects=objects, materials=context.materials, format=FORMAT,
                    native_units=None, native_up="y", warnings=context.warnings,
                    dependencies=context.dependencies)
