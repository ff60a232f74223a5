"""Every function and class a stage package exports has a numpydoc docstring with its parameters and returns."""

from __future__ import annotations

import importlib
import inspect

import pytest
from numpydoc.validate import validate

#: The stage packages whose ``__all__`` is their public face.
STAGES = [
    "passive3d",
    "passive3d.scene",
    "passive3d.design",
    "passive3d.optics",
    "passive3d.slm",
    "passive3d.render",
    "passive3d.wave",
    "passive3d.viewer",
    "passive3d.experiments",
    "passive3d.dynamic",
    "passive3d.progress",
    "passive3d.warm",
]

#: GL08: no docstring; PR01: a parameter not documented; PR02: a documented parameter that does not exist.
CHECKS = {"GL08", "PR01", "PR02"}
#: RT01: no Returns section (functions only: a class's docstring documents its constructor).
FUNCTION_CHECKS = CHECKS | {"RT01"}


def _public_objects():
    for stage in STAGES:
        module = importlib.import_module(stage)
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                yield pytest.param(obj, id=f"{stage}.{name}")


@pytest.mark.parametrize("obj", list(_public_objects()))
def test_public_docstring(obj):
    checks = CHECKS if inspect.isclass(obj) else FUNCTION_CHECKS
    result = validate(f"{obj.__module__}.{obj.__qualname__}")
    found = [f"{code}: {message}" for code, message in result["errors"] if code in checks]
    assert not found, "\n".join(found)


def test_every_stage_declares_its_face():
    for stage in STAGES:
        module = importlib.import_module(stage)
        assert module.__all__, stage
        for name in module.__all__:
            assert hasattr(module, name), f"{stage}.{name}"
