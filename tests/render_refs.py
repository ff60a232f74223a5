"""Reference-image fixture for the renderer tests.

A missing reference fails the test. Set ``PASSIVE3D_REGEN_REFERENCES=1`` to
(re)write the references from the current code, then inspect them.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REFERENCE_DIR = Path(__file__).parent / "reference"
REGEN_ENV = "PASSIVE3D_REGEN_REFERENCES"


def check_reference(name: str, values: np.ndarray, rtol: float, atol: float) -> None:
    """Compare ``values`` with ``tests/reference/<name>.npy`` (fail if missing, regenerate on request)."""
    path = REFERENCE_DIR / f"{name}.npy"
    if os.environ.get(REGEN_ENV) == "1":
        REFERENCE_DIR.mkdir(parents=True, exist_ok=True)
        np.save(path, np.asarray(values))
        return
    if not path.is_file():
        pytest.fail(f"reference image {path.name} is missing; regenerate with {REGEN_ENV}=1 and inspect it")
    ref = np.load(path)
    assert ref.shape == values.shape, f"{name}: shape {values.shape} != reference {ref.shape}"
    np.testing.assert_allclose(values, ref, rtol=rtol, atol=atol, err_msg=f"{name} differs from its reference")
