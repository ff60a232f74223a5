"""Size guard: refuse a scene whose arrays would not fit the machine, up front.

The estimate counts the float64 arrays a scene and its design hold at their
peak, from shapes alone, so a too-large scene file is refused in
milliseconds with the estimated memory rather than after minutes of work.

Peak model (bytes)
------------------
* target depth grid of ``n_t`` samples: the depth, its two slopes (tracing,
  :func:`passive3d.scene.target_surface`), the bump field's height and two
  slopes and about four index/temporary arrays while evaluating it:
  ``TARGET_ARRAYS * 8 * n_t``;
* each display layer of ``n_s`` SLM cells: the height, the mapped
  coordinates, the relief and temporaries of the Claim 1 / back-layer
  construction: ``LAYER_ARRAYS * 8 * n_s`` for the two layers together;
* a loaded source (image, array, mesh raster) of ``n_src`` samples decoded
  and converted once: ``SOURCE_ARRAYS * 8 * n_src``;
* the material map, int16 per dot.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import SceneError

#: float64 arrays alive per target sample at the peak (see module docstring).
TARGET_ARRAYS = 12
#: float64 arrays alive per SLM cell for both layers of a design together.
LAYER_ARRAYS = 14
#: float64 copies of a loaded source made while decoding and resampling.
SOURCE_ARRAYS = 3
#: Share of the available memory a scene may plan to use; the rest is left
#: for the interpreter, the figures and whatever else runs on the machine.
USABLE_FRACTION = 0.5


@dataclass(frozen=True)
class MemoryEstimate:
    """Estimated peak memory (bytes) of a scene and what it is made of."""

    target_bytes: int
    layer_bytes: int
    source_bytes: int
    material_bytes: int

    @property
    def total(self) -> int:
        """The estimated peak: the sum of the parts (bytes)."""
        return self.target_bytes + self.layer_bytes + self.source_bytes + self.material_bytes


def format_bytes(n: float) -> str:
    """``1536 -> '1.5 KiB'``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if abs(n) < 1024 or unit == "TiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024.0
    return f"{n:.3g} TiB"  # pragma: no cover


def estimate_memory(target_shape: tuple[int, int], dot_shape: tuple[int, int],
                    slm_shape: tuple[int, int] | None = None,
                    source_shape: tuple[int, int] | None = None) -> MemoryEstimate:
    """Peak memory of a scene (and its design on ``slm_shape`` layers) from shapes alone."""
    n_t = int(target_shape[0]) * int(target_shape[1])
    n_d = int(dot_shape[0]) * int(dot_shape[1])
    n_s = int(slm_shape[0]) * int(slm_shape[1]) if slm_shape else 0
    n_src = int(source_shape[0]) * int(source_shape[1]) if source_shape else 0
    return MemoryEstimate(TARGET_ARRAYS * 8 * n_t, LAYER_ARRAYS * 8 * n_s,
                          SOURCE_ARRAYS * 8 * n_src, 2 * n_d)


def available_memory() -> int | None:
    """Memory this process may still use (bytes): the smaller of MemAvailable and a cgroup limit.

    ``None`` where neither can be read (then the guard only checks the
    estimate against ``max_bytes`` if given).
    """
    candidates: list[int] = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                candidates.append(int(line.split()[1]) * 1024)
                break
    except (OSError, ValueError, IndexError):
        pass
    for cg in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(cg).read_text().strip()
        except OSError:
            continue
        if text.isdigit() and int(text) < 1 << 60:
            used = 0
            for cur in ("/sys/fs/cgroup/memory.current", "/sys/fs/cgroup/memory/memory.usage_in_bytes"):
                try:
                    used = int(Path(cur).read_text().strip())
                    break
                except (OSError, ValueError):
                    continue
            candidates.append(max(int(text) - used, 0))
    if not candidates:
        try:
            candidates.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            return None
    return min(candidates)


def check_fits(estimate: MemoryEstimate, what: str = "scene", available: int | None = None,
               fraction: float = USABLE_FRACTION) -> None:
    """Raise :class:`SceneError` if ``estimate`` exceeds ``fraction`` of the available memory.

    Parameters
    ----------
    estimate : MemoryEstimate
    what : str
        Name used in the message (e.g. the scene file).
    available : int, optional
        Bytes available; default :func:`available_memory`.
    fraction : float
        Share of ``available`` the scene may use.
    """
    avail = available_memory() if available is None else int(available)
    if avail is None:
        return
    limit = fraction * avail
    if estimate.total > limit:
        raise SceneError(
            f"{what} is too large for this machine: it needs about {format_bytes(estimate.total)} "
            f"(target grid {format_bytes(estimate.target_bytes)}, display layers "
            f"{format_bytes(estimate.layer_bytes)}, source {format_bytes(estimate.source_bytes)}), "
            f"but only {format_bytes(limit)} may be used ({math.floor(fraction * 100)} % of "
            f"{format_bytes(avail)} available); lower scene.samples_per_dot, enlarge scene.dot_size "
            "or shrink scene.size"
        )
