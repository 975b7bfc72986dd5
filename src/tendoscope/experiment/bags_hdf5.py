"""HDF5 recordings (part of :mod:`tendoscope.experiment.bags`, which re-exports
:func:`read_hdf5` and :func:`write_hdf5`; the layouts and the ``--map`` roles are documented
there).

Every HDF5 file is untrusted: a dataset is checked before it is read (numbers in a dataset,
not a group; at most :data:`tendoscope.limits.MAX_DATASET_VALUES` values by its declared
shape; no external storage, virtual datasets or external links), and root attributes must
be one-line metadata.
"""

from __future__ import annotations

import os

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.recording import FORMAT_TAG, Recording
from tendoscope.fileio import atomic_write


def _need(module: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise InputError("convert", f"{module.split('.')[0]} not installed",
                         "pip install 'tendoscope[bags]' for MCAP and HDF5 files") from None


def read_hdf5(path, mapping=None) -> Recording:
    """A :class:`Recording` from an HDF5 file (layout in the module docstring)."""
    h5py = _need("h5py")
    p = os.fspath(path)
    m = {"t": "/actuator/t", "y": "/actuator/y", "mocap_t": "/mocap/t", "tip": "/mocap/tip"}
    given = {k: v for k, (v, _) in (mapping or {}).items()}
    m.update(given)
    try:
        fh = h5py.File(p, "r")
    except OSError as e:
        raise InputError("input", p, f"a readable HDF5 file ({e})") from None
    except Exception as e:   # a damaged file can raise anything from the C library
        raise InputError("input", p, f"a readable HDF5 file ({type(e).__name__})") from None
    with fh:
        fam = "T" if "T" in given or ("u" not in given and _h5_has(fh, "/actuator/T", "map T")) else "u"
        m.setdefault(fam, f"/actuator/{fam}")

        def ds(role, required=True, ndim=None, width=None):
            name = m[role]
            if not _h5_has(fh, name, f"map {role}"):
                if required or role in given:
                    raise InputError(f"map {role}", name, "a dataset of the file")
                return None
            a = _h5_read(fh, name, f"map {role}")
            if ndim == 2 and a.ndim == 1:
                a = a[:, None]
            if (ndim is not None and a.ndim != ndim) or (width is not None and a.shape[-1] != width):
                raise InputError(f"map {role}", f"{name} of shape {a.shape}",
                                 f"a {ndim}-d dataset" + (f" with {width} columns" if width else ""))
            return a

        t = ds("t", ndim=1)
        if len(t) < 2:
            raise InputError("map t", f"{m['t']} with {len(t)} value(s)", "at least two actuator sample times")
        y = ds("y", ndim=2)
        if y.shape[1] < 1:
            raise InputError("map y", f"{m['y']} of shape {y.shape}", "one column per tendon (at least one)")
        f = ds(fam, ndim=2, width=y.shape[1])
        for role, a in (("y", y), (fam, f)):
            if len(a) != len(t):
                raise InputError(f"map {role}", f"{len(a)} rows", f"one row per time sample ({len(t)})")
        mt = ds("mocap_t", required=False, ndim=1)
        tip = ds("tip", required=False, ndim=2, width=3)
        markers, marker_X = None, ()
        if _h5_has(fh, "/mocap/markers", "/mocap/markers"):
            markers = _h5_read(fh, "/mocap/markers", "/mocap/markers")
            try:
                marker_X = tuple(float(x) for x in np.atleast_1d(fh["/mocap/markers"].attrs.get("marker_X", [])))
            except (TypeError, ValueError):
                raise InputError("/mocap/markers", "attribute marker_X", "marker arc lengths [m] (numbers)") from None
            if markers.ndim != 3 or markers.shape[1:] != (len(marker_X), 3):
                raise InputError("/mocap/markers", f"shape {markers.shape}", "(M, n_markers, 3) with "
                                 "attribute marker_X holding n_markers arc lengths [m]")
        if mt is None:
            mt = np.zeros(0)
        if tip is None:
            tip = np.full((len(mt), 3), np.nan)
        if len(tip) != len(mt) or (markers is not None and len(markers) != len(mt)):
            raise InputError("map tip", f"{len(tip)} rows", f"one row per mocap time ({len(mt)})")
        meta = _h5_metadata(fh)
    return Recording(t, y, -f if fam == "T" else f, mt, tip, marker_X, markers, metadata=meta, path=p)


def _h5_has(fh, name: str, field: str) -> bool:
    """Whether ``name`` exists in ``fh``; every link on its path must be a hard or soft link
    inside the file (an external link, which would read another file, is an error)."""
    import h5py

    if not name.startswith("/"):
        name = "/" + name
    parts = [q for q in name.split("/") if q]
    if not parts:
        raise InputError(field, name, "a dataset path such as /actuator/t")
    cur = ""
    for q in parts:
        parent, cur = cur or "/", cur + "/" + q
        try:
            if q not in fh[parent]:
                return False
            link = fh[parent].get(q, getlink=True)
        except (KeyError, TypeError, AttributeError, OSError, RuntimeError):
            return False
        if isinstance(link, h5py.ExternalLink):
            raise InputError(field, f"{name} (an external link to {link.filename}:{link.path})",
                             "a dataset stored in this file (external links are not followed)")
    return True


def _h5_read(fh, name: str, field: str) -> np.ndarray:
    """Dataset ``name`` as float64, after checking what it is before reading any data: a
    dataset (not a group), of integers or floats (not strings, compounds, references),
    stored in this file (no external storage, no virtual dataset), with at most
    :data:`tendoscope.limits.MAX_DATASET_VALUES` values."""
    import h5py

    from tendoscope.limits import MAX_DATASET_VALUES

    try:
        obj = fh[name]
    except Exception as e:
        raise InputError(field, name, f"a readable dataset ({type(e).__name__})") from None
    if not isinstance(obj, h5py.Dataset):
        raise InputError(field, f"{name} (a {type(obj).__name__.lower()})", "a dataset of numbers")
    if obj.dtype.kind not in "iuf" or obj.dtype.fields is not None or obj.dtype.subdtype is not None:
        raise InputError(field, f"{name} of type {obj.dtype}", "a dataset of integers or floats")
    if obj.external or obj.is_virtual:
        raise InputError(field, name, "a dataset stored in this file (external or virtual storage, "
                         "which reads other files, is refused)")
    size = 1
    for d in obj.shape or ():
        size *= int(d)
    if size > MAX_DATASET_VALUES:
        raise InputError(field, f"{name} of shape {obj.shape}", f"at most {MAX_DATASET_VALUES} values "
                         "(tendoscope.limits)")
    try:
        return np.asarray(obj[()], dtype=float)
    except Exception as e:   # a damaged file, a filter that is not available, ...
        raise InputError(field, name, f"a readable dataset ({type(e).__name__}: {str(e)[:80]})") from None


def _h5_metadata(fh) -> dict:
    """The root attributes (but ``format``) as text metadata, each at most
    :data:`tendoscope.limits.MAX_LINE_CHARS` characters; strings or numbers only."""
    from tendoscope.limits import MAX_LINE_CHARS

    meta = {}
    for k in fh.attrs:
        if k == "format":
            continue
        try:
            aid = fh.attrs.get_id(k)
            if aid.get_storage_size() > MAX_LINE_CHARS:
                raise InputError(f"attribute {k!r}", f"{aid.get_storage_size()} bytes",
                                 f"metadata of at most {MAX_LINE_CHARS} bytes")
            v = fh.attrs[k]
        except InputError:
            raise
        except Exception as e:
            raise InputError(f"attribute {k!r}", type(e).__name__, "a readable string or number") from None
        if isinstance(v, bytes):
            v = v.decode("utf-8", "replace")
        text = str(v)
        if len(text) > MAX_LINE_CHARS or "\n" in text:
            raise InputError(f"attribute {k!r}", text, "a one-line metadata value")
        meta[str(k)] = text
    return meta


def write_hdf5(path, rec: Recording) -> None:
    """Write ``rec`` as HDF5 in tendoscope's layout (module docstring), atomically."""
    h5py = _need("h5py")

    def write(tmp):
        with h5py.File(tmp, "w") as fh:
            fh.attrs["format"] = FORMAT_TAG
            for k, v in rec.metadata.items():
                if k != "markers":
                    fh.attrs[k] = str(v)
            fh["/actuator/t"] = rec.t
            fh["/actuator/y"] = rec.y_a
            fh["/actuator/u"] = rec.u_a
            fh["/mocap/t"] = rec.mocap_t
            fh["/mocap/tip"] = rec.tip
            if rec.marker_X:
                fh["/mocap/markers"] = rec.markers
                fh["/mocap/markers"].attrs["marker_X"] = np.array(rec.marker_X)
            for name, unit in (("/actuator/t", "s"), ("/actuator/y", "m"), ("/actuator/u", "N"),
                               ("/mocap/t", "s"), ("/mocap/tip", "m")):
                fh[name].attrs["unit"] = unit

    atomic_write(path, write)


# --------------------------------------------------------------------------- convert
