"""Objects for grasping: procedural families, pybullet random_urdfs and YCB, processed into
watertight meshes, convex pieces, SDF grids and surface point clouds, with a frozen split."""

from object_models.asset import ObjectAsset
from object_models.errors import ObjectError
from object_models.library import ObjectLibrary
from object_models.sdf import SdfGrid
from object_models.split import DEFAULT_OBJECT_ID, ObjectInfo

__all__ = ["DEFAULT_OBJECT_ID", "ObjectAsset", "ObjectError", "ObjectInfo", "ObjectLibrary", "SdfGrid"]
