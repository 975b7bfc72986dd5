"""Import and export of recordings as ROS 2 bags (MCAP) and HDF5 files (extra ``bags``).

Both convert to and from :class:`~tendoscope.experiment.recording.Recording`; the
converted recording is checked with the CSV loader's own rules
(:func:`~tendoscope.experiment.recording.load_recording`) before it is written.

MCAP (ROS 2, CDR)
-----------------
A *map* says which topic and field give each column family (``--map ROLE=TOPIC:FIELD``,
repeatable):

=========  =====================================  ===================================
role       meaning [unit]                          typical message and field
=========  =====================================  ===================================
``y``      tendon length changes, one per tendon  ``sensor_msgs/JointState:position``,
           [m] (negative = reeled in)             ``std_msgs/Float64MultiArray:data``
``u``      actuator forces [N] (``u = -T <= 0``)   ``sensor_msgs/JointState:effort``
``T``      *or* tensions [N] (``T >= 0``)          ``std_msgs/Float64MultiArray:data``
``tip``    measured tip position [m], base frame  ``geometry_msgs/PointStamped:point``
``m<i>``   measured marker ``i`` [m]               ``geometry_msgs/PointStamped:point``
=========  =====================================  ===================================

``FIELD`` is a dotted attribute path in the decoded message; its value is a sequence of
numbers (``data``, ``position``, ``effort``) or a point (``x, y, z``). Tendon ``k`` is
element ``k`` of the sequence, in the message's order. Time stamps are the message header
stamp (``--time header``, the default; messages without a header, such as
``Float64MultiArray``, need ``--time log``) or the bag's log time (``--time log``), in
seconds from the Unix epoch (or whatever clock the robot used). An actuator sample is a
``y`` message; its forces are those of the ``u``/``T`` message with the same time stamp,
or the nearest one within ``--sync`` seconds (default 0: the same stamp; ``y`` samples
without forces are dropped, with a warning). Markers need the ``markers`` metadata.

The layout tendoscope writes (``tendoscope convert REC.csv -o OUT.mcap``), which is also
the default map when none is given: ``/tendons`` (``sensor_msgs/JointState``, names
``tendon1..n``, ``position = y`` [m], ``effort = u`` [N]), ``/mocap/tip`` and
``/mocap/marker<i>`` (``geometry_msgs/PointStamped``, ``frame_id`` ``base``), header stamp
= log time = ``t``; the recording's metadata (``gravity``, ``markers``, ...) in an MCAP
metadata record named ``tendoscope``.

HDF5
----
Datasets (float64) and attributes, the layout written and read by default::

    /actuator/t        (K,)        s
    /actuator/y        (K, n)      m
    /actuator/u        (K, n)      N        (or /actuator/T: tensions, N)
    /mocap/t           (M,)        s        (optional group)
    /mocap/tip         (M, 3)      m        NaN where missing
    /mocap/markers     (M, nm, 3)  m        NaN where missing; attribute marker_X [m]
    attributes of /: the recording metadata (strings), format = "tendoscope recording v1"

Other dataset names are given with ``--map ROLE=/path`` for the roles ``t``, ``y``,
``u`` (or ``T``), ``mocap_t``, ``tip``.

Round trips CSV -> MCAP -> CSV and CSV -> HDF5 -> CSV keep every value: times travel as
integer nanoseconds (MCAP) or float64 (HDF5), and converted CSVs are written with ``repr``
(:data:`CSV_DECIMALS`), which reads back as the same float64.

Time precision: bag stamps are integer nanoseconds. Stamps up to
:data:`ABSOLUTE_TIME_MAX_NS` (11.6 days: a robot clock since boot, tendoscope's own bags)
are kept as seconds ``t = ns / 1e9``, exact to well below 1 ns. Later stamps (Unix-epoch
times such as ``1780000000010000000`` ns, which a float64 second count would round to
``1780000000.009999990``) make ``t`` relative to the first stamp, and the origin is kept,
exactly, as the integer metadata ``time_origin_ns``; :func:`write_mcap` adds it back, so
MCAP -> CSV -> MCAP gives the same stamps.

Untrusted files
---------------
Bags and HDF5 files may come from elsewhere. Before any message is decoded, every MCAP chunk
is measured with a bounded decompression (never more than
:data:`tendoscope.limits.MAX_BAG_CHUNK_BYTES` + 1 bytes produced) and the bag's total
decompressed size is capped (:data:`~tendoscope.limits.MAX_BAG_BYTES`), whatever the chunk
headers claim. An HDF5 dataset is checked before its data are read: it must be a dataset
(not a group) of integers or floats (no strings, compounds, references), stored in the file
(external storage, virtual datasets and external links, which would read other files, are
refused) with at most :data:`~tendoscope.limits.MAX_DATASET_VALUES` values by its declared
shape; root attributes are one-line metadata of at most
:data:`~tendoscope.limits.MAX_LINE_CHARS` bytes. Every problem is one
:class:`~tendoscope.errors.InputError`.
"""

from __future__ import annotations

import os
import re
import tempfile
import warnings
from array import array

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.bags_hdf5 import _need, read_hdf5, write_hdf5  # noqa: F401  (re-exported)
from tendoscope.experiment.recording import (
    Recording,
    RecordingWarning,
    load_recording,
    save_recording,
)
from tendoscope.fileio import atomic_write

CSV_DECIMALS = {"t_decimals": None, "y_decimals": None, "force_decimals": None, "position_decimals": None}
"""Numbers of a converted CSV: ``repr`` (shortest text that reads back as the same float64),
so every value round-trips exactly."""

TIME_ORIGIN_KEY = "time_origin_ns"
"""Metadata key: the instant [integer ns, the bag's clock] the recording's times ``t`` count
from (absent: 0)."""

ABSOLUTE_TIME_MAX_NS = 10**15
"""Bag stamps up to this [ns] (11.6 days) are kept as absolute seconds (float64 resolves
them to well below 1 ns); later stamps, such as Unix-epoch times, make the times relative to
the first stamp, with the origin in :data:`TIME_ORIGIN_KEY`."""

METADATA_NAME = "tendoscope"
"""Name of the MCAP metadata record holding the recording's metadata."""

TENDONS_TOPIC = "/tendons"
TIP_TOPIC = "/mocap/tip"
MARKER_TOPIC = "/mocap/marker{i}"

_ROLE = re.compile(r"^(y|u|T|tip|m\d+)$")
_H5_ROLES = ("t", "y", "u", "T", "mocap_t", "tip")

# ROS 2 message definitions (inline, as in a bag's schema records: no ROS install needed)
_HEADER_DEF = "builtin_interfaces/Time stamp\nstring frame_id\n"
_TIME_DEF = "int32 sec\nuint32 nanosec\n"
_SEP = "=" * 80 + "\n"
JOINT_STATE_DEF = ("std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
                   "float64[] effort\n" + _SEP + "MSG: std_msgs/Header\n" + _HEADER_DEF + _SEP
                   + "MSG: builtin_interfaces/Time\n" + _TIME_DEF)
FLOAT64_MULTI_ARRAY_DEF = (
    "std_msgs/MultiArrayLayout layout\nfloat64[] data\n" + _SEP
    + "MSG: std_msgs/MultiArrayLayout\nstd_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n" + _SEP
    + "MSG: std_msgs/MultiArrayDimension\nstring label\nuint32 size\nuint32 stride\n")
POINT_STAMPED_DEF = ("std_msgs/Header header\ngeometry_msgs/Point point\n" + _SEP + "MSG: std_msgs/Header\n"
                     + _HEADER_DEF + _SEP + "MSG: builtin_interfaces/Time\n" + _TIME_DEF + _SEP
                     + "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n")


def parse_map(items, h5: bool = False) -> dict[str, tuple[str, str]]:
    """``ROLE=TOPIC:FIELD`` (MCAP) or ``ROLE=/dataset`` (HDF5) items -> ``{role: (topic or
    dataset, field)}``."""
    out: dict[str, tuple[str, str]] = {}
    for i, item in enumerate(items or []):
        role, sep, rest = str(item).partition("=")
        role = role.strip()
        if role in out:
            raise InputError(f"map[{i}]", item, f"each role once ({role} is mapped twice)")
        ok = role in _H5_ROLES if h5 else bool(_ROLE.match(role))
        if not sep or not ok or not rest.strip():
            exp = ("ROLE=/dataset with ROLE one of " + ", ".join(_H5_ROLES) if h5 else
                   "ROLE=TOPIC:FIELD with ROLE y, u, T, tip or m<i> (e.g. y=/tendons:position)")
            raise InputError(f"map[{i}]", item, exp)
        if h5:
            out[role] = (rest.strip(), "")
        else:
            topic, sep2, fld = rest.strip().rpartition(":")
            if not sep2 or not topic or not fld:
                raise InputError(f"map[{i}]", item, "ROLE=TOPIC:FIELD, e.g. u=/tendons:effort")
            out[role] = (topic, fld)
    if "u" in out and "T" in out:
        raise InputError("map", "both u and T", "forces u or tensions T, not both")
    return out


# --------------------------------------------------------------------------- validation


def _checked(rec: Recording, out_csv: str | None, n_tendons, robot_length) -> Recording:
    """Write ``rec`` as CSV (atomically, to ``out_csv`` if given, through
    :func:`tendoscope.fileio.atomic_write`: a symlink's target is replaced and the umask
    respected) after checking it with the loader's rules; returns the loaded recording."""
    from tendoscope.fileio import check_output_file

    d = os.path.dirname(os.path.abspath(check_output_file(out_csv, "out"))) if out_csv else None
    fd, tmp = tempfile.mkstemp(prefix=".tendoscope-convert.", suffix=".csv", dir=d)
    os.close(fd)
    try:
        save_recording(tmp, rec, **CSV_DECIMALS)
        with warnings.catch_warnings(record=True) as wl:
            warnings.simplefilter("always", RecordingWarning)
            try:
                loaded = load_recording(tmp, n_tendons, robot_length=robot_length)
            except InputError as e:
                raise InputError(f"converted recording: {e.field.replace(tmp, 'row')}", e.value,
                                 e.expected) from None
        for w in wl:
            warnings.warn(str(w.message).replace(tmp, "converted recording"), RecordingWarning, stacklevel=3)
        if out_csv:
            atomic_write(out_csv, lambda t2: os.replace(tmp, t2), field="out")
            loaded.path = out_csv
        return loaded
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


# --------------------------------------------------------------------------- MCAP


def _field(msg, path: str, where: str):
    v = msg
    for part in path.split("."):
        if not hasattr(v, part):
            raise InputError(where, f"no field {path!r}", "a field of the message (e.g. position, effort, "
                             "data, point)")
        v = getattr(v, part)
    if all(hasattr(v, a) for a in ("x", "y", "z")):
        return [float(v.x), float(v.y), float(v.z)]
    try:
        return [float(x) for x in v]
    except TypeError:
        return [float(v)]


def _stamp_ns(msg, where):
    h = getattr(msg, "header", None)
    if h is None or not hasattr(h, "stamp"):
        raise InputError(where, "no header stamp", "messages with a header (or --time log)")
    return int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec)


def default_mcap_map(topics) -> dict[str, tuple[str, str]]:
    """The map of tendoscope's own layout (the topics present among ``topics``)."""
    m = {"y": (TENDONS_TOPIC, "position"), "u": (TENDONS_TOPIC, "effort")}
    if TIP_TOPIC in topics:
        m["tip"] = (TIP_TOPIC, "point")
    i = 1
    while MARKER_TOPIC.format(i=i) in topics:
        m[f"m{i}"] = (MARKER_TOPIC.format(i=i), "point")
        i += 1
    return m


def _decompressed_size(chunk, cap: int) -> int:
    """The size of ``chunk`` decompressed, read with a bounded output (at most ``cap + 1``
    bytes are ever produced), so a compression bomb is measured, not allocated."""
    if chunk.compression in ("", "none"):
        return len(chunk.data)
    if chunk.compression == "zstd":
        import io

        import zstandard

        declared = zstandard.frame_content_size(chunk.data)
        if declared > cap:
            return declared
        with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data)) as r:
            n = 0
            while n <= cap:
                part = r.read(min(1 << 20, cap + 1 - n))
                if not part:
                    break
                n += len(part)
            return n
    if chunk.compression == "lz4":
        import lz4.frame

        d = lz4.frame.LZ4FrameDecompressor()
        n = len(d.decompress(chunk.data, max_length=min(1 << 20, cap + 1)))
        while n <= cap and not d.needs_input and not d.eof:
            n += len(d.decompress(b"", max_length=min(1 << 20, cap + 1 - n)))
        return n
    raise InputError("input", chunk.compression, "MCAP chunks compressed with zstd, lz4 or not at all")


def check_mcap_size(path) -> None:
    """:class:`InputError` if the MCAP bag at ``path`` decompresses to more than
    :data:`tendoscope.limits.MAX_BAG_BYTES` in all or
    :data:`~tendoscope.limits.MAX_BAG_CHUNK_BYTES` in one chunk. Every chunk is measured
    (its declared size and its actual bounded decompression) before any message is read."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    from tendoscope.limits import MAX_BAG_BYTES, MAX_BAG_CHUNK_BYTES

    p = os.fspath(path)
    total = 0
    with open(p, "rb") as fh:
        for rec in StreamReader(fh, emit_chunks=True).records:
            if not isinstance(rec, Chunk):
                continue
            n = max(int(rec.uncompressed_size), 0)
            if n <= MAX_BAG_CHUNK_BYTES:
                n = max(n, _decompressed_size(rec, MAX_BAG_CHUNK_BYTES))
            if n > MAX_BAG_CHUNK_BYTES:
                raise InputError("input", p, f"an MCAP bag whose chunks decompress to at most {MAX_BAG_CHUNK_BYTES} "
                                 f"bytes (a chunk of {n} bytes; tendoscope.limits)", full=True)
            total += n
            if total > MAX_BAG_BYTES:
                raise InputError("input", p, f"an MCAP bag that decompresses to at most {MAX_BAG_BYTES} bytes "
                                 "(tendoscope.limits); split the bag", full=True)


class _RoleBuffer:
    """The stamps [ns] and values of one role's messages, in compact arrays (8 bytes per
    number, as :class:`~tendoscope.experiment.recording.RecordingAccumulator`): decoded
    messages are dropped as soon as their numbers are taken, so memory follows the numbers
    kept, not the messages or the bag's decompressed size."""

    __slots__ = ("ns", "vals", "width", "where")

    def __init__(self, where: str):
        self.ns, self.vals, self.width, self.where = array("q"), array("d"), None, where

    def add(self, ns: int, values: list, where: str) -> None:
        from tendoscope.limits import MAX_LIST_ITEMS

        if self.width is None:
            if not 0 < len(values) <= MAX_LIST_ITEMS:
                raise InputError(where, f"{len(values)} values", f"1 to {MAX_LIST_ITEMS} numbers per message")
            self.width = len(values)
        elif len(values) != self.width:
            raise InputError(self.where, "rows of different lengths", "the same number of values in every message")
        self.ns.append(ns)
        self.vals.extend(values)

    @property
    def nbytes(self) -> int:
        return len(self.ns) * 8 + len(self.vals) * 8

    def __len__(self) -> int:
        return len(self.ns)

    def arrays(self, width: int | None = None):
        """``(ns, values)``: sorted unique stamps (int64) and their values (N, width); of
        messages with the same stamp the last one counts."""
        w = self.width or (width or 1)
        if width is not None and self.width is not None and self.width != width:
            raise InputError(self.where, f"{self.width} values", f"{width} values per message")
        ns = np.frombuffer(self.ns, dtype=np.int64) if len(self.ns) else np.zeros(0, dtype=np.int64)
        v = np.frombuffer(self.vals, dtype=float).reshape(-1, w) if len(self.vals) else np.zeros((0, w))
        order = np.argsort(ns, kind="stable")
        s = ns[order]
        last = np.ones(len(s), dtype=bool)
        last[:-1] = s[1:] != s[:-1]
        return s[last], v[order[last]]


def read_mcap(path, mapping=None, time_source: str = "header", sync: float = 0.0, stats: dict | None = None
              ) -> Recording:
    """A :class:`Recording` from a ROS 2 MCAP bag (see the module docstring); not yet
    checked with the CSV rules (:func:`convert` does that).

    Streaming: the bag is decoded chunk by chunk and each message's mapped numbers go into
    compact arrays (8 bytes per number and stamp); ``stats``, if given, gets ``messages``
    (decoded) and ``buffered_bytes`` (the arrays' size at the end, their peak)."""
    _need("mcap")
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    if time_source not in ("header", "log"):
        raise InputError("time", time_source, "'header' or 'log'")
    if not sync >= 0:
        raise InputError("sync", sync, "a time tolerance >= 0 [s]")
    p = os.fspath(path)
    try:
        fh = open(p, "rb")
    except OSError as e:
        raise InputError("input", p, f"a readable .mcap file ({e.strerror or e})") from None
    with fh:
        try:
            check_mcap_size(p)
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            topics = {c.topic for c in summary.channels.values()} if summary else set()
            metadata = {}
            for m in reader.iter_metadata():
                if m.name == METADATA_NAME:
                    metadata.update(m.metadata)
            mapping = dict(mapping) if mapping else default_mcap_map(topics)
            for role, (topic, _) in mapping.items():
                if summary is not None and topic not in topics:
                    raise InputError(f"map {role}", topic, "a topic of the bag (" + ", ".join(sorted(topics)) + ")")
            if "y" not in mapping or not ({"u", "T"} & set(mapping)):
                raise InputError("map", ",".join(mapping), "roles y and u (or T) at least")
            by_topic: dict[str, list[tuple[str, str]]] = {}
            for role, (topic, fld) in mapping.items():
                by_topic.setdefault(topic, []).append((role, fld))
            data = {r: _RoleBuffer(f"map {r} ({mapping[r][0]})") for r in mapping}
            count = 0
            for _schema, channel, message, ros in reader.iter_decoded_messages(topics=list(by_topic)):
                count += 1
                for role, fld in by_topic[channel.topic]:
                    where = f"{channel.topic} (role {role}) at log time {message.log_time} ns"
                    ns = message.log_time if time_source == "log" else _stamp_ns(ros, where)
                    data[role].add(ns, _field(ros, fld, where), where)
        except InputError:
            raise
        except Exception as e:  # a damaged or foreign file
            raise InputError("input", p, f"a readable ROS 2 MCAP bag ({type(e).__name__}: {e})") from None
    if stats is not None:
        stats["messages"] = count
        stats["buffered_bytes"] = sum(b.nbytes for b in data.values())
    fam = "T" if "T" in mapping else "u"
    if not len(data["y"]):
        raise InputError(f"map y ({mapping['y'][0]})", "no messages", "tendon length samples")
    y_ns, yv = data["y"].arrays()
    f_ns, fv = data[fam].arrays(yv.shape[1] if len(data[fam]) else None)
    # each length sample with the force of the same stamp, else the nearest within --sync
    j = np.searchsorted(f_ns, y_ns)
    jc = np.minimum(j, max(len(f_ns) - 1, 0))
    exact = (j < len(f_ns)) & (f_ns[jc] == y_ns) if len(f_ns) else np.zeros(len(y_ns), dtype=bool)
    pick = np.where(exact, jc, -1)
    tol = int(round(sync * 1e9))
    if tol > 0 and len(f_ns):
        left = np.maximum(j - 1, 0)
        dl = np.where(j > 0, y_ns - f_ns[left], np.iinfo(np.int64).max)
        dr = np.where(j < len(f_ns), f_ns[jc] - y_ns, np.iinfo(np.int64).max)
        best = np.where(dl <= dr, left, jc)          # a tie goes to the earlier force
        near = ~exact & (np.minimum(dl, dr) <= tol)
        pick = np.where(near, best, pick)
    keep = np.flatnonzero(pick >= 0)
    if len(keep) < len(y_ns):
        warnings.warn(f"{p}: {len(y_ns) - len(keep)} of {len(y_ns)} length samples without a force sample "
                      f"within {sync:g} s dropped", RecordingWarning, stacklevel=2)
    if not len(keep):
        raise InputError(f"map {fam} ({mapping[fam][0]})", "no force sample at the length stamps",
                         f"forces stamped like the lengths, or within --sync (now {sync:g} s)")
    y = yv[keep]
    f = fv[pick[keep]]
    del yv, fv
    u = -f if fam == "T" else f
    # mocap: the union of the tip / marker times
    mroles = [r for r in mapping if r == "tip" or r.startswith("m")]
    marker_roles = sorted((r for r in mroles if r != "tip"), key=lambda r: int(r[1:]))
    if marker_roles and [int(r[1:]) for r in marker_roles] != list(range(1, len(marker_roles) + 1)):
        raise InputError("map", ",".join(marker_roles), "markers m1, m2, ... numbered consecutively")
    mdata = {r: data[r].arrays(3) for r in mroles}
    m_ns = np.unique(np.concatenate([mdata[r][0] for r in mroles])) if mroles else np.zeros(0, dtype=np.int64)
    last = int(max(y_ns[-1], m_ns[-1] if len(m_ns) else 0))
    origin = _time_origin([int(y_ns[0])] + [int(x) for x in m_ns[:1]], last)
    metadata.pop(TIME_ORIGIN_KEY, None)
    if origin:
        metadata[TIME_ORIGIN_KEY] = str(origin)
    t = (y_ns[keep] - origin) / 1e9   # exact integer difference, then one rounding
    tip = np.full((len(m_ns), 3), np.nan)
    mk = np.full((len(m_ns), len(marker_roles), 3), np.nan)
    for r in mroles:
        ns_r, v_r = mdata[r]
        at = np.searchsorted(m_ns, ns_r)   # every stamp of the role is in the union
        if r == "tip":
            tip[at] = v_r
        else:
            mk[at, marker_roles.index(r)] = v_r
    del mdata
    marker_X = ()
    if marker_roles:
        if "markers" not in metadata:
            raise InputError("map", ",".join(marker_roles), "marker arc lengths in the bag's tendoscope metadata "
                             "('markers'); convert without the marker roles otherwise")
        from tendoscope.experiment.recording import parse_vector

        marker_X = parse_vector("markers", metadata["markers"], len(marker_roles), "m", p)
    return Recording(t, y, u, (m_ns.astype(np.int64) - origin) / 1e9, tip if "tip" in mapping else
                     np.full((len(m_ns), 3), np.nan), marker_X, mk, metadata=dict(metadata), path=p)


def _time_origin(firsts: list[int], last: int) -> int:
    """0 when stamps up to ``last`` [ns] are exact as float64 seconds; else the earliest of
    ``firsts`` (times are then kept relative to it)."""
    return min(firsts) if last > ABSOLUTE_TIME_MAX_NS else 0


def _origin_ns(rec: Recording) -> int:
    """The recording's :data:`TIME_ORIGIN_KEY` metadata [ns] (0 without)."""
    v = str(rec.metadata.get(TIME_ORIGIN_KEY, "0")).strip()
    try:
        from tendoscope.parsing import parse_int

        return parse_int(v)
    except ValueError:
        raise InputError(f"metadata[{TIME_ORIGIN_KEY!r}]", v, "an integer number of nanoseconds") from None


def _ns(t: float, origin: int = 0) -> int:
    return origin + int(round(float(t) * 1e9))


def _stamp(ns: int) -> dict:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return {"sec": sec, "nanosec": nsec}


def write_mcap(path, rec: Recording) -> None:
    """Write ``rec`` as a ROS 2 MCAP bag in tendoscope's layout (module docstring),
    atomically."""
    _need("mcap_ros2")
    from mcap_ros2.writer import Writer

    n = rec.n_tendons
    names = [f"tendon{k + 1}" for k in range(n)]

    def write(tmp):
        with open(tmp, "wb") as fh:
            w = Writer(fh)
            js = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE_DEF)
            ps = w.register_msgdef("geometry_msgs/msg/PointStamped", POINT_STAMPED_DEF)
            meta = {k: str(v) for k, v in rec.metadata.items()}
            if rec.marker_X:
                meta["markers"] = ", ".join(repr(float(x)) for x in rec.marker_X)
            w.add_metadata(METADATA_NAME, meta)
            o = _origin_ns(rec)
            events = [(_ns(t, o), 0, k) for k, t in enumerate(rec.t)]
            events += [(_ns(t, o), 1, j) for j, t in enumerate(rec.mocap_t)]
            for ns, kind, k in sorted(events):
                if kind == 0:
                    w.write_message(TENDONS_TOPIC, js, {
                        "header": {"stamp": _stamp(ns), "frame_id": "base"}, "name": names,
                        "position": [float(v) for v in rec.y_a[k]], "velocity": [],
                        "effort": [float(v) for v in rec.u_a[k]]}, log_time=ns, publish_time=ns)
                    continue
                triples = [(TIP_TOPIC, rec.tip[k])] + [(MARKER_TOPIC.format(i=i + 1), rec.markers[k, i])
                                                      for i in range(len(rec.marker_X))]
                for topic, p in triples:
                    if np.all(np.isfinite(p)):
                        w.write_message(topic, ps, {"header": {"stamp": _stamp(ns), "frame_id": "base"},
                                                    "point": {"x": float(p[0]), "y": float(p[1]),
                                                              "z": float(p[2])}},
                                        log_time=ns, publish_time=ns)
            w.finish()

    atomic_write(path, write)


# --------------------------------------------------------------------------- HDF5


def kind_of(path) -> str:
    """``"mcap"``, ``"hdf5"`` or ``"csv"`` from the file name."""
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext == ".mcap":
        return "mcap"
    if ext in (".h5", ".hdf5", ".hdf"):
        return "hdf5"
    if ext == ".csv":
        return "csv"
    raise InputError("file", os.fspath(path), "a .csv, .mcap or .h5/.hdf5 file")


def read_any(path, mapping_items=None, time_source="header", sync=0.0, n_tendons=None,
             robot_length=None) -> Recording:
    """Any supported file as a checked :class:`Recording` (CSV rules applied)."""
    kind = kind_of(path)
    if kind == "csv":
        return load_recording(path, n_tendons, robot_length=robot_length)
    if kind == "mcap":
        rec = read_mcap(path, parse_map(mapping_items), time_source, sync)
    else:
        rec = read_hdf5(path, parse_map(mapping_items, h5=True))
    return _checked(rec, None, n_tendons, robot_length)


def convert(src, dst, mapping_items=None, time_source="header", sync=0.0, n_tendons=None,
            robot_length=None) -> Recording:
    """Convert between CSV, MCAP and HDF5 (by file extension); the result is written
    atomically and returned."""
    ko = kind_of(dst)
    if ko == "csv":
        ki = kind_of(src)
        if ki == "csv":
            rec = load_recording(src, n_tendons, robot_length=robot_length)
            return _checked(rec, os.fspath(dst), n_tendons, robot_length)
        rec = read_mcap(src, parse_map(mapping_items), time_source, sync) if ki == "mcap" else \
            read_hdf5(src, parse_map(mapping_items, h5=True))
        return _checked(rec, os.fspath(dst), n_tendons, robot_length)
    rec = read_any(src, mapping_items, time_source, sync, n_tendons, robot_length)
    (write_mcap if ko == "mcap" else write_hdf5)(dst, rec)
    return rec
