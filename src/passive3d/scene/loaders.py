"""Loaders for the scenes people bring, in one namespace.

Every loader turns a file into plain arrays (depth in metres, material
indices) and raises :class:`~passive3d.errors.SceneError` with a message that
names the file and the fix on anything it cannot read. None of them writes
files. They live by kind:

* :mod:`.heightmap` — PNG / TIFF / ``.npy`` height maps to depths, resampling;
* :mod:`.mesh` — OBJ / STL / PLY meshes rasterised along the optical axis;
* :mod:`.occlusion` — self-occlusion of a height field within ``±Ω_M``;
* :mod:`.labels` — material maps, text and logo masks;
* :mod:`.files` — the file checks and image-size limit they share.
"""

from __future__ import annotations

from .files import MAX_IMAGE_PIXELS
from .heightmap import (
    ARRAY_SUFFIXES,
    IMAGE_SUFFIXES,
    depth_from_range,
    depth_from_scale,
    full_scale,
    height_file_shape,
    read_height_values,
    resample,
)
from .labels import image_mask, read_material_map, text_mask
from .mesh import (
    EDGE_SLACK,
    MESH_SUFFIXES,
    RASTER_CHUNK_PAIRS,
    SAME_HIT_RELATIVE,
    VIEW_AXES,
    MeshPlacement,
    MeshRaster,
    MeshReport,
    check_mesh,
    mesh_height_field,
    orient_mesh,
    place_mesh,
    rasterize_mesh,
    read_mesh,
)
from .occlusion import OcclusionReport, occlusion_report

__all__ = [
    "ARRAY_SUFFIXES", "EDGE_SLACK", "IMAGE_SUFFIXES", "MAX_IMAGE_PIXELS", "MESH_SUFFIXES", "RASTER_CHUNK_PAIRS",
    "SAME_HIT_RELATIVE", "VIEW_AXES", "MeshPlacement", "MeshRaster", "MeshReport", "OcclusionReport",
    "check_mesh", "depth_from_range", "depth_from_scale", "full_scale", "height_file_shape", "image_mask",
    "mesh_height_field", "occlusion_report", "orient_mesh", "place_mesh", "rasterize_mesh", "read_height_values",
    "read_material_map", "read_mesh", "resample", "text_mask",
]
