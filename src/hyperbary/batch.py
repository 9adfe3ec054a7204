"""Hyperbolic layouts of a folder of meshes, as a batch on a Dask cluster.

Every mesh is one task, sent by its topology (:func:`mesh_kind`): a disk is
laid out in the Poincare disk (:class:`hyperbary.param.TutteSolver`, measured
by :func:`hyperbary.param.parameterization_quality`), any other surface is
uniformized (:func:`hyperbary.surface.uniformize`: a closed genus-0 mesh on
the sphere, genus 1 on a flat torus, chi < 0 in the hyperbolic plane; its
group, lattice or positions on S^2 written beside it as
``STEM-hyperbolic.json``, the name kept for every geometry).  Each writes
``OUTDIR/STEM-hyperbolic.obj`` (positions and ``vt``) and, if asked, two
pictures.  A mesh that fails (not a disk, unreadable, ...) gives a summary row
with its error and does not stop the others.  The summary is written as
``OUTDIR/summary.csv`` and ``OUTDIR/summary.json``.

The tasks run on a ``dask.distributed`` cluster: the one of a given
``Client`` or scheduler address (its workers must have hyperbary installed
and see the same file system as the caller, since they read the meshes and
write the results themselves), or else a ``LocalCluster`` started for the
batch and closed after it.
"""

from __future__ import annotations

import csv
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ._optional import require
from ._tolerances import PARAM_MAX_RADIUS, PARAM_T_RANGE
from ._validate import check_choice, check_int, check_real
from .io.atomic import atomic_output, same_file
from .io.meshes import MESH_SUFFIXES, read_mesh, write_obj
from .mesh import DiskMesh, checked_vertices, mesh_topology
from .param import BOUNDARY_KINDS, DEFAULT_RADIUS, METHODS, SOLVERS, WEIGHT_KINDS, TutteSolver, quality_of

__all__ = ["MESH_JOBS", "SUMMARY_FIELDS", "check_batch_options", "disk_job", "is_cylinder", "mesh_kind", "mesh_paths",
           "output_names", "parameterize_batch", "summary_table", "uniformization_summary",
           "write_uniformization_obj"]

#: Columns of the summary rows, in order.
SUMMARY_FIELDS = ("mesh", "kind", "vertices", "faces", "boundary_vertices", "flipped", "degenerate",
                  "area_distortion_median", "conformal_distortion_median", "seconds", "solver",
                  "status", "error", "output")


def mesh_paths(folder):
    """The mesh files (OBJ, OFF, PLY, STL) directly in ``folder``, sorted by name.

    Parameters
    ----------
    folder : str or path-like

    Returns
    -------
    list of pathlib.Path

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> for name in ("b.off", "a.obj", "notes.txt"):
    ...     _ = open(os.path.join(d, name), "w").write("")
    >>> [p.name for p in mesh_paths(d)]
    ['a.obj', 'b.off']
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"folder {folder} is not a directory")
    return sorted((p for p in folder.iterdir() if p.suffix.lower() in MESH_SUFFIXES and p.is_file()),
                  key=lambda p: p.name)


#: The name ending of a batch's meshes (``STEM-hyperbolic.obj``); a folder's files with
#: it are an earlier run's outputs, not inputs.
OUTPUT_SUFFIX = "-hyperbolic.obj"


def _earlier_output(path):
    """Whether ``path`` is a mesh an earlier batch wrote: named ``*-hyperbolic.obj`` and
    starting with :func:`hyperbary.io.meshes.write_obj`'s header line."""
    if not path.name.endswith(OUTPUT_SUFFIX):
        return False
    try:
        with open(path, "rb") as f:
            return f.readline().rstrip() == b"# written by hyperbary"
    except OSError:
        return False


def output_names(paths):
    """One output stem per input: STEM, or STEM_SUFFIX where two inputs share a stem.

    Parameters
    ----------
    paths : sequence of pathlib.Path

    Returns
    -------
    list of str

    Examples
    --------
    >>> from pathlib import Path
    >>> output_names([Path("a.obj"), Path("a.off"), Path("b.ply")])
    ['a_obj', 'a_off', 'b']

    Distinct even where a disambiguated name is another input's stem, and
    without regard to case (a case-insensitive file system):

    >>> output_names([Path("a.obj"), Path("a.off"), Path("a_obj.obj"), Path("a.OBJ")])
    ['a_obj', 'a_off', 'a_obj_2', 'a_obj_3']
    """
    stems = [p.stem.casefold() for p in paths]
    dup = {s for s in stems if stems.count(s) > 1}
    names, taken = [], set()
    for p, s in zip(paths, stems):
        name = f"{p.stem}_{p.suffix[1:].lower()}" if s in dup else p.stem
        base, k = name, 2
        while name.casefold() in taken:
            name = f"{base}_{k}"
            k += 1
        taken.add(name.casefold())
        names.append(name)
    return names


def disk_job(V, topology, options, report=lambda **fields: None):
    """Lay out one disk-like mesh: the job of :data:`MESH_JOBS` ``["disk"]``.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Checked vertices.
    topology : hyperbary.mesh.MeshTopology
        Of the mesh's faces (refused unless a disk, with the reason).
    options : dict
        From :func:`check_batch_options`.
    report : callable, optional
        Called as ``report(vertices=..., faces=..., boundary_vertices=...)``
        once the mesh is checked and ``report(solver=...)`` once the solver
        is chosen, so that the summary row has them even if a later step
        fails.

    Returns
    -------
    mesh : hyperbary.mesh.DiskMesh
    UV : ndarray, shape (n, 2)
        Poincare coordinates (NaN rows for unreferenced vertices).
    quality : hyperbary.param.ParameterizationQuality
    solver : str
        The linear solver used.

    Examples
    --------
    >>> from hyperbary.mesh import mesh_topology
    >>> from hyperbary.data import disk_surface
    >>> V, F = disk_surface(100)
    >>> mesh, UV, q, solver = disk_job(V, mesh_topology(F, len(V)), check_batch_options())
    >>> q.flipped, solver
    (0, 'superlu')
    """
    dm = DiskMesh.from_topology(V, topology)
    report(vertices=int(dm.n), faces=int(len(dm.F)), boundary_vertices=int(len(dm.loop)))
    solver = TutteSolver.from_mesh(dm, weights=options["weights"], method=options["method"],
                                   t=options["t"], solver=options["solver"])
    report(solver=solver.solver)
    UV = solver.solve(options["boundary"], options["radius"], options["sides"])
    q = quality_of(dm, UV, options["boundary"], options["radius"], options["sides"])
    return dm, UV, q, solver.solver


def _disk_task(V, F, topology, options, report, obj_path, png_base, name):
    """A disk: :func:`disk_job`, then the OBJ (``vt`` per vertex) and the pictures."""
    dm, UV, q, _ = disk_job(V, topology, options, report)
    report(kind="disk (parameterize)", flipped=q.flipped, degenerate=q.degenerate,
           area_distortion_median=q.area_distortion[1], conformal_distortion_median=q.conformal_distortion[1])
    outputs = [write_obj(obj_path, V, dm.F, UV)]
    if png_base is not None:
        from .plot import parameterization_figures   # matplotlib only when drawing

        base = Path(png_base)
        title = f"{name}: {options['boundary']}, {options['method']}, {options['weights']}"
        outputs += parameterization_figures(dm.V, dm.F, UV, base.with_name(base.name + ".png"),
                                            base.with_name(base.name + "-surface.png"), boundary=dm.loop,
                                            title=title)
    return outputs


def _surface_task(V, F, topology, options, report, obj_path, png_base, name):
    """A surface other than a disk: :func:`hyperbary.surface.uniformize` (the sphere for genus
    0, a flat torus for genus 1, the hyperbolic plane for chi < 0), then the OBJ, its
    summary as JSON (:func:`uniformization_summary`) and the pictures."""
    from .surface import uniformize

    report(vertices=int(topology.referenced.sum()), faces=int(len(F)),
           boundary_vertices=int(sum(len(b) for b in topology.boundary_loops)))
    U = uniformize(V, F)
    q = U.quality
    loops = len(getattr(U, "boundary_loops", ()))
    report(kind=f"genus {U.genus}, {loops} boundary loops (uniformize, {U.geometry})",
           flipped=int(q["flipped"]), conformal_distortion_median=float(q["distortion_median"]))
    if not U.converged:
        raise RuntimeError(f"the metric did not converge (angle error {U.angle_error:.2e})")
    outputs = [write_uniformization_obj(obj_path, V, F, U)]
    group = Path(obj_path).with_suffix(".json")
    with atomic_output(group) as tmp:
        tmp.write_text(json.dumps(uniformization_summary(U)))
    outputs.append(group)
    if png_base is not None:
        from .plot import (cylinder_checkerboard_figure, cylinder_strip_figure, save_figure, sphere_checkerboard_figure,
                           textured_surface_figure, torus_checkerboard_figure, torus_lattice_figure,
                           universal_cover_figure)

        base = Path(png_base)
        if is_cylinder(U):
            first = cylinder_strip_figure(U, title=f"{name}: flat cylinder, modulus {U.modulus:.6f}")
            second = cylinder_checkerboard_figure(V, F, U, title=name)
        elif U.geometry == "spherical":
            first, second = sphere_checkerboard_figure(V, U, title=f"{name}: on the sphere"), None
        elif U.geometry == "euclidean":
            first = torus_lattice_figure(U, title=f"{name}: flat torus, tau = {U.modulus.real:.4f} + {U.modulus.imag:.4f} i")
            second = torus_checkerboard_figure(V, F, U, title=name)
        else:
            first = universal_cover_figure(U, depth=2, title=f"{name}: universal cover")
            second = textured_surface_figure(V, U, title=name)
        outputs.append(save_figure(first, base.with_name(base.name + ".png")))
        if second is not None:
            outputs.append(save_figure(second, base.with_name(base.name + "-surface.png")))
    return outputs


def write_uniformization_obj(path, V, F, U):
    """The OBJ of a uniformization: hyperbolic and flat, one ``vt`` per corner of the
    fundamental domain (seams as separate indices); spherical, one ``vt`` per vertex, its
    (longitude, latitude) on S^2 scaled to [0, 1] (the positions themselves go to the JSON).
    Returns the path."""
    if U.geometry == "spherical":
        P = U.positions
        vt = np.stack([(np.arctan2(P[:, 1], P[:, 0]) + np.pi) / (2 * np.pi),
                       np.arcsin(np.clip(P[:, 2], -1.0, 1.0)) / np.pi + 0.5], axis=1)
        return write_obj(path, V, U.faces, vt)
    faces = U.faces if U.geometry == "hyperbolic" else np.asarray(F)
    return write_obj(path, V, faces, U.uv, faces_uv=U.faces_uv)


def is_cylinder(U):
    """Whether a uniformization is an annulus's flat cylinder (``uniformize_annulus``)."""
    return U.geometry == "euclidean" and len(getattr(U, "boundary_loops", ())) == 2


def uniformization_summary(U):
    """The figures of a uniformization (:func:`hyperbary.surface.uniformize`) as JSON-ready data.

    Hyperbolic: the deck group as Lorentz matrices (3 x 3, preserving diag(1, 1, -1),
    hyperboloid time coordinate last); generator ``k`` carries side ``side_b[k]`` of the cut
    onto side ``side_a[k]``.  Euclidean: the two translations (3 x 3 homogeneous), the
    lattice (rows omega_1, omega_2) and the modulus tau; an annulus's cylinder: the
    translation by the circumference, the modulus, the loops and the cut.  Spherical: the
    positions on S^2.
    """
    def mats(A):
        return None if A is None else np.asarray(A).tolist()

    common = {"geometry": U.geometry, "genus": int(U.genus), "euler_characteristic": int(U.euler_characteristic),
              "iterations": int(U.iterations), "angle_error": float(U.angle_error), "flips": int(U.flips),
              "quality": {k: float(v) for k, v in U.quality.items()}}
    if U.geometry == "spherical":
        return {**common, "convention": "unit vectors, one per vertex, the vertices' centroid at the origin",
                "infinity": int(U.infinity), "positions": mats(U.positions)}
    if is_cylinder(U):
        return {**common, "convention": "3x3 homogeneous translation of the plane by the circumference (1, 0); "
                                        "the first boundary loop on y = 0, the second on y = modulus "
                                        "(height / circumference)",
                "generators": mats(U.generators), "modulus": float(U.modulus),
                "boundary_loops": [b.tolist() for b in U.boundary_loops], "cut_path": U.cut_path.tolist()}
    if U.geometry == "euclidean":
        tau = complex(U.modulus)
        return {**common, "convention": "3x3 homogeneous translations of the plane; lattice rows omega_1, "
                                        "omega_2 (area 1, omega_1 along +x); modulus tau = omega_2 / omega_1",
                "generators": mats(U.generators), "lattice": mats(U.lattice), "modulus": [tau.real, tau.imag]}
    return {
        **common,
        "convention": "3x3 Lorentz matrices preserving diag(1, 1, -1), hyperboloid time coordinate last; "
                      "generator k carries side_b[k] of the cut onto side_a[k]",
        "boundary_loops": len(U.boundary_loops),
        "generators": mats(U.generators), "canonical_basis": mats(U.canonical_basis),
        "boundary_holonomies": mats(U.boundary_holonomies),
    }


#: The task of each kind of mesh (:func:`mesh_kind`): it computes, writes its outputs and
#: fills the summary row through ``report``; called as
#: ``task(V, F, topology, options, report, obj_path, png_base, name)``, returning the paths
#: written.  A kind without a task of its own goes to ``"disk"``, which refuses it with the
#: reason (and, for a surface of negative Euler characteristic, points at uniformize).
MESH_JOBS = {"disk": _disk_task, "surface": _surface_task}


def mesh_kind(topology):
    """``"disk"`` for a topological disk, else ``"surface"`` for a connected,
    oriented manifold (closed or with several boundary loops), else
    ``"other"``.

    Parameters
    ----------
    topology : hyperbary.mesh.MeshTopology

    Returns
    -------
    str

    Examples
    --------
    >>> from hyperbary.mesh import mesh_topology
    >>> mesh_kind(mesh_topology([[0, 1, 2], [0, 2, 3]]))
    'disk'
    >>> mesh_kind(mesh_topology([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]))   # a sphere
    'surface'
    """
    if topology.is_disk:
        return "disk"
    if topology.is_manifold and topology.is_oriented and topology.n_components == 1:
        return "surface"
    return "other"


def _param_one(path, obj_path, png_base, options):
    """Parameterize one mesh; never raises: failures become the row's error."""
    t0 = time.perf_counter()
    row = dict.fromkeys(SUMMARY_FIELDS)
    row.update(mesh=Path(path).name, status="error", error="", output="")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", UserWarning)
            V, F = read_mesh(path)
            V = checked_vertices(V)
            topology = mesh_topology(F, len(V))
            task = MESH_JOBS.get(mesh_kind(topology), MESH_JOBS["disk"])
            outputs = task(V, F, topology, options, row.update, obj_path, png_base, row["mesh"])
        row.update(status="ok", output=";".join(str(p) for p in outputs),
                   error="; ".join(sorted({f"warning: {w.message}" for w in caught})))
    except Exception as exc:  # a failed mesh is reported in its row, whatever the cause
        msg = str(exc).splitlines()[0] if str(exc) else ""
        row["error"] = f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__
    row["seconds"] = time.perf_counter() - t0
    return row


def check_batch_options(boundary="circle", radius=DEFAULT_RADIUS, sides=None, method="klein",
                        weights="mean_value", t=1e-3, solver="auto"):
    """The options of :func:`parameterize_batch`, checked before any task
    starts, as the dict the jobs of :data:`MESH_JOBS` take.

    Examples
    --------
    >>> check_batch_options("polygon", sides=5)["sides"]
    5
    """
    if isinstance(boundary, str):
        check_choice(boundary, "boundary", BOUNDARY_KINDS)
    else:
        raise TypeError("boundary must be a name ('circle', 'square', 'polygon') in a batch; "
                        f"got {type(boundary).__name__}")
    if boundary == "polygon":
        if sides is None:
            raise ValueError("boundary='polygon' needs sides=k (an integer >= 3)")
        sides = check_int(sides, "sides", minimum=3)
    elif sides is not None and not (boundary == "square" and sides == 4):
        raise ValueError(f"sides is only used with boundary='polygon'; got sides={sides!r}")
    check_choice(method, "method", METHODS)
    check_choice(weights, "weights", WEIGHT_KINDS)
    check_choice(solver, "solver", SOLVERS)
    radius = check_real(radius, "radius", lo=0.0, hi=PARAM_MAX_RADIUS, lo_open=True)
    t = check_real(t, "t", lo=PARAM_T_RANGE[0], hi=PARAM_T_RANGE[1])
    return dict(boundary=boundary, radius=radius, sides=sides, method=method, weights=weights, t=t,
                solver=solver)


def parameterize_batch(paths, outdir, client=None, scheduler=None, boundary="circle", radius=DEFAULT_RADIUS,
                       sides=None, method="klein", weights="mean_value", t=1e-3, solver="auto", png=False,
                       n_workers=None):
    """Parameterize many meshes on a Dask cluster, one task per mesh.

    Parameters
    ----------
    paths : str, path-like, or sequence of them
        Mesh files, or one folder (its meshes: :func:`mesh_paths`).
    outdir : str or path-like
        Where ``STEM-hyperbolic.obj`` (``STEM_SUFFIX-...`` where two inputs
        share a stem), the optional ``STEM-hyperbolic.png`` and
        ``STEM-hyperbolic-surface.png``, and ``summary.csv`` /
        ``summary.json`` are written (created if missing).
    client : distributed.Client, optional
        Run on this client's cluster.
    scheduler : str, optional
        Or connect to this scheduler address (e.g. ``"tcp://host:8786"``).
        With neither, a ``LocalCluster`` (``n_workers`` processes, one
        thread each) is started and closed afterwards.
    boundary, radius, sides, method, weights, t, solver
        As in :func:`hyperbary.param.parameterize` (``boundary`` by name).
    png : bool
        Also draw the two pictures of each mesh.
    n_workers : int, optional
        Workers of the LocalCluster (default: ``min(cpus, meshes)``).

    Returns
    -------
    list of dict
        One row per mesh, in the order of ``paths``, with the keys
        :data:`SUMMARY_FIELDS`; ``status`` is ``"ok"`` or ``"error"``
        (then ``error`` says why and the quality fields are None; for an
        ``"ok"`` row it lists the warnings, if any).  ``seconds`` is the
        task's time on its worker (read to write).

    Notes
    -----
    With the default ``LocalCluster`` the workers are processes: a script
    that calls this needs the usual ``if __name__ == "__main__":`` guard.

    Examples
    --------
    >>> import tempfile, os
    >>> from hyperbary.io.meshes import write_obj
    >>> from hyperbary.data import disk_surface
    >>> d = tempfile.mkdtemp()
    >>> _ = write_obj(os.path.join(d, "cup.obj"), *disk_surface(200))
    >>> _ = open(os.path.join(d, "bad.off"), "w").write("OFF\\n3 1 0\\n0 0 0\\n1 0 0\\n0 1 0\\n3 0 1 1\\n")
    >>> from distributed import Client, LocalCluster
    >>> with LocalCluster(n_workers=1, processes=False, dashboard_address=":0") as cluster, \\
    ...         Client(cluster) as client:
    ...     rows = parameterize_batch(d, os.path.join(d, "out"), client=client)
    >>> [(r["mesh"], r["status"], r["flipped"]) for r in rows]
    [('bad.off', 'error', None), ('cup.obj', 'ok', 0)]
    """
    if isinstance(paths, (str, Path)):
        p = Path(paths)
        # a folder: its meshes, but not the outputs of an earlier run written there
        paths = [q for q in mesh_paths(p) if not _earlier_output(q)] if p.is_dir() else [p]
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("paths: no mesh files (OBJ, OFF, PLY, STL) to parameterize")
    options = check_batch_options(boundary, radius, sides, method, weights, t, solver)
    if client is not None and scheduler is not None:
        raise ValueError("give client or scheduler, not both")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    jobs = []
    for p, stem in zip(paths, output_names(paths)):
        obj = outdir / f"{stem}{OUTPUT_SUFFIX}"
        png_base = outdir / f"{stem}-hyperbolic" if png else None
        targets = [obj] + ([png_base.with_name(png_base.name + s) for s in (".png", "-surface.png")] if png else [])
        if any(q.resolve() == i.resolve() or same_file(q, i) for q in targets for i in paths):
            raise ValueError(f"outdir {outdir}: output {obj.name} would overwrite an input file")
        jobs.append((str(p.absolute()), str(obj.absolute()), None if png_base is None else str(png_base.absolute())))

    distributed = require("distributed", "dask", purpose="the batch on a Dask cluster")
    Client, LocalCluster = distributed.Client, distributed.LocalCluster

    cluster = own_client = None
    try:
        if client is None:
            if scheduler is not None:
                client = own_client = Client(scheduler)
            else:
                import os

                workers = n_workers or max(1, min(os.cpu_count() or 1, len(jobs)))
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
                client = own_client = Client(cluster)
        futures = [client.submit(_param_one, *job, options, pure=False) for job in jobs]
        # a bar on a terminal as meshes finish (in any order); rows stay in the order of paths
        with tqdm(total=len(futures), desc="meshes", file=sys.stderr, leave=False, disable=None) as bar:
            for _ in distributed.as_completed(futures):
                bar.update()
        rows = []
        for (path, _, _), fut in zip(jobs, futures):
            try:
                rows.append(fut.result())
            except Exception as exc:  # the task itself died (worker lost, ...)
                row = dict.fromkeys(SUMMARY_FIELDS)
                row.update(mesh=Path(path).name, status="error", output="",
                           error=f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
                rows.append(row)
    finally:
        if own_client is not None:
            own_client.close()
        if cluster is not None:
            cluster.close()
    _write_summary(outdir, rows)
    return rows


def _write_summary(outdir, rows):
    with atomic_output(outdir / "summary.csv") as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=SUMMARY_FIELDS)
        w.writeheader()
        w.writerows(rows)
    clean = [{k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in r.items()} for r in rows]
    with atomic_output(outdir / "summary.json") as tmp:
        tmp.write_text(json.dumps(clean, indent=1) + "\n")


def summary_table(rows):
    """The summary rows of :func:`parameterize_batch` as a printable table.

    Parameters
    ----------
    rows : list of dict

    Returns
    -------
    str

    Examples
    --------
    >>> print(summary_table([dict(mesh="a.obj", kind="disk", vertices=10, faces=12, flipped=0,
    ...       area_distortion_median=1.5, conformal_distortion_median=1.1, seconds=0.2,
    ...       status="ok", error="")]))
    mesh   kind  vertices  faces  flipped  area med  conf med  time s  status
    a.obj  disk        10     12        0       1.5       1.1    0.20  ok
    """
    def fmt(v, spec):
        return "-" if v is None else format(v, spec)

    head = ["mesh", "kind", "vertices", "faces", "flipped", "area med", "conf med", "time s", "status"]
    body = []
    for r in rows:
        status = r["status"] if r["status"] == "ok" else f"{r['status']}: {r.get('error') or ''}"
        body.append([str(r["mesh"]), str(r.get("kind") or "-"), fmt(r.get("vertices"), "d"), fmt(r.get("faces"), "d"),
                     fmt(r.get("flipped"), "d"), fmt(r.get("area_distortion_median"), ".4g"),
                     fmt(r.get("conformal_distortion_median"), ".4g"), fmt(r.get("seconds"), ".2f"), status])
    width = [max(len(x) for x in col) for col in zip(head, *body)]
    lines = []
    for cells in [head] + body:
        parts = [cells[0].ljust(width[0])] + [c.rjust(w) for c, w in zip(cells[1:-1], width[1:-1])] + [cells[-1]]
        lines.append("  ".join(parts).rstrip())
    return "\n".join(lines)
