"""Former home of the mesh files and the disk checks, kept so that existing
imports work: files are in :mod:`hyperbary.io.meshes`, topology in
:mod:`hyperbary.mesh`."""

from .io.meshes import MESH_SUFFIXES, read_mesh, write_obj
from .mesh import DiskMesh, checked_faces, validated_disk_mesh

__all__ = ["DiskMesh", "MESH_SUFFIXES", "read_mesh", "write_obj", "validated_disk_mesh", "checked_faces"]
