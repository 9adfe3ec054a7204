"""Former home of the batch, kept so that existing imports work: see
:mod:`hyperbary.param.batch`."""

from .param.batch import SUMMARY_FIELDS, mesh_paths, parameterize_batch, summary_table

__all__ = ["SUMMARY_FIELDS", "mesh_paths", "parameterize_batch", "summary_table"]
