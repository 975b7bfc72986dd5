"""Stream endpoints: where live readings come from and where estimates go.

Addresses (``SRC`` of ``tendoscope live --input`` and ``DST`` of ``--output`` /
``tendoscope replay --to``):

``-``
    stdin / stdout, one text line per message.
``udp://HOST:PORT``
    one UDP datagram per message (UTF-8). ``live`` binds ``HOST:PORT`` and receives;
    ``replay`` sends to it.
``zmq+tcp://HOST:PORT``
    ZeroMQ over TCP (pyzmq, extra ``live``). As an input, ``live`` *connects* a SUB socket
    to a publisher that binds ``HOST:PORT`` (a DAQ, ``tendoscope replay``); as an output,
    ``live`` *binds* a PUB socket there. ``replay`` binds an XPUB socket and waits for the
    first subscriber before it starts, so that no sample is lost to ZeroMQ's slow-joiner
    effect.
anything else (``live --output`` only)
    a CSV file path (see :class:`CsvSink`).

Memory is bounded on every transport: a stdin line or a datagram is read up to
:data:`~tendoscope.limits.MAX_LINE_CHARS` characters (the rest of a longer line is read and
discarded: one ``bad`` message); the ZeroMQ SUB socket queues at most :data:`ZMQ_HWM`
messages (``RCVHWM``) and refuses messages over :data:`ZMQ_MAX_MESSAGE_BYTES`
(``MAXMSGSIZE``: ZeroMQ drops the connection of a peer that sends one, and reconnects);
PUB / XPUB sockets queue at most :data:`ZMQ_HWM` messages per subscriber (``SNDHWM``) and
then *drop* for a subscriber that does not read, so a stalled subscriber never grows the
sender. Losses are reported, never hidden: the UDP receiver reads the kernel's drop
counter (Linux ``SO_RXQ_OVFL``) into ``os_dropped``; any transport's losses show as gaps of
the ``"seq"`` numbers that ``replay`` puts in its messages.

Security: none of these transports authenticates or encrypts. Anyone who can reach a bound
port can send samples (UDP) or read the estimates (ZeroMQ PUB); keep them on loopback
(``127.0.0.1``, the default of every example) or a trusted network, and tunnel (``ssh -L``)
to reach another machine.

Every receive has a timeout (:data:`POLL_INTERVAL`), so a quiet stream never blocks the
loop: ``live`` ends after ``--idle-timeout`` seconds without a message, on the end message
``{"end": true}`` (which ``replay`` sends last on sockets), at EOF on stdin, or on Ctrl-C.
"""

from __future__ import annotations

import os
import socket
import sys
import time
from dataclasses import dataclass

from tendoscope.errors import InputError
from tendoscope.limits import MAX_LINE_CHARS

POLL_INTERVAL = 0.05
"""[s] longest a receive call blocks before the loop checks its time limits."""

UDP_RECEIVE_BUFFER = 4 * 1024 * 1024
"""[bytes] UDP receive buffer asked of the OS, so that bursts (a replay at full speed) are
queued rather than dropped while an estimate is computed."""

ZMQ_HWM = 1000
"""ZeroMQ high-water mark [messages] of every socket (``RCVHWM`` / ``SNDHWM``): 1 s at 1 kHz;
beyond it ZeroMQ drops (counted as ``"seq"`` gaps by the receiver)."""

ZMQ_MAX_MESSAGE_BYTES = MAX_LINE_CHARS
"""Largest ZeroMQ message ``live`` accepts [bytes] (``MAXMSGSIZE``)."""

ZMQ_REDIAL_S = 0.5
"""[s] after a ZeroMQ disconnection with no new connection this long (and nothing left to
read), the SUB dials the publisher again (ZeroMQ itself does not after a protocol error)."""

SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)
"""Linux socket option: each datagram carries the kernel's count of datagrams dropped on
this socket so far (``socket(7)``)."""

END_MESSAGE = '{"end": true}'
"""The last message ``replay`` sends on a socket; ``live`` stops when it arrives."""


@dataclass(frozen=True)
class Address:
    """A parsed stream address: ``kind`` ``"stdio"``, ``"udp"``, ``"zmq"`` or ``"file"``."""

    kind: str
    host: str = ""
    port: int = 0
    path: str = ""

    @property
    def text(self) -> str:
        if self.kind == "stdio":
            return "-"
        if self.kind == "file":
            return self.path
        return f"{'udp' if self.kind == 'udp' else 'zmq+tcp'}://{self.host}:{self.port}"


def parse_address(field: str, text: str, files: bool = False) -> Address:
    """``-``, ``udp://HOST:PORT``, ``zmq+tcp://HOST:PORT`` or (``files``) a file path."""
    s = str(text).strip()
    if s == "-":
        return Address("stdio")
    for scheme, kind in (("udp://", "udp"), ("zmq+tcp://", "zmq")):
        if s.startswith(scheme):
            host, sep, port = s[len(scheme):].rpartition(":")
            try:
                p = int(port)
            except ValueError:
                p = -1
            if not sep or not host or not 0 < p < 65536:
                raise InputError(field, text, f"{scheme}HOST:PORT with a port in 1..65535")
            return Address(kind, host.strip("[]"), p)
    if "://" in s:
        raise InputError(field, text, "'-', udp://HOST:PORT or zmq+tcp://HOST:PORT"
                         + (" or a .csv file path" if files else ""))
    if not files:
        raise InputError(field, text, "'-', udp://HOST:PORT or zmq+tcp://HOST:PORT")
    return Address("file", path=s)


def _zmq():
    try:
        import zmq
    except ImportError:
        raise InputError("zmq+tcp", "pyzmq not installed",
                         "pip install 'tendoscope[live]' for ZeroMQ streams") from None
    return zmq


# --------------------------------------------------------------------------- sources


class _Endpoint:
    def close(self) -> None:
        """Release the socket / file (nothing for stdin and stdout)."""


def _udp_socket(host: str):
    return socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_DGRAM)


class Source(_Endpoint):
    """Messages in: :meth:`receive` returns ``(text, arrival)`` with ``arrival`` the
    ``time.perf_counter()`` when the message was received, ``(None, t)`` when nothing came
    within :data:`POLL_INTERVAL`, and raises ``EOFError`` at the end of the stream."""

    def receive(self):
        raise NotImplementedError


class LineSource(Source):
    """Text lines from a stream (stdin: its bytes decoded as UTF-8, undecodable bytes
    replaced): blocks until a line or EOF. A line longer than
    :data:`~tendoscope.limits.MAX_LINE_CHARS` is returned cut to that length plus one
    character (so that the parser refuses it: one ``bad`` message); the rest of it is read
    in chunks of that size and dropped (``receive`` returns ``(None, t)`` meanwhile, so the
    loop stays responsive): memory stays bounded on ``< /dev/zero``."""

    def __init__(self, stream=None):
        self._detach = False
        self._discarding = False
        if stream is None:
            stream = sys.stdin
            if getattr(stream, "buffer", None) is not None:
                import io

                stream = io.TextIOWrapper(stream.buffer, encoding="utf-8", errors="replace", newline=None)
                self._detach = True
        self.stream = stream

    def receive(self):
        cap = MAX_LINE_CHARS
        line = self.stream.readline(cap + 1)
        t = time.perf_counter()
        if line == "":
            raise EOFError
        if self._discarding:   # the rest of an over-long line: read, dropped, not counted again
            self._discarding = not line.endswith("\n")
            return None, t
        if len(line) > cap and not line.endswith("\n"):
            self._discarding = True
        return line, t

    def close(self):
        if self._detach:
            self.stream.detach()
            self._detach = False


class UdpSource(Source):
    """Datagrams on a bound UDP socket. ``last_address``: the source address of the last
    datagram (the engine keeps one sender); ``dropped``: the kernel's count of datagrams
    dropped on this socket because its buffer was full (Linux ``SO_RXQ_OVFL``; ``None``
    where the platform does not give it)."""

    def __init__(self, addr: Address):
        self.sock = _udp_socket(addr.host)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECEIVE_BUFFER)
            self.sock.bind((addr.host, addr.port))
        except OSError as e:
            self.sock.close()
            raise InputError("input", addr.text, f"an address this machine can bind ({e.strerror or e})") from None
        self.sock.settimeout(POLL_INTERVAL)
        self.last_address = None
        self.dropped = None
        self._anc = 0
        if sys.platform.startswith("linux") and hasattr(self.sock, "recvmsg"):
            try:
                self.sock.setsockopt(socket.SOL_SOCKET, SO_RXQ_OVFL, 1)
                self._anc = socket.CMSG_SPACE(4)
                self.dropped = 0
            except OSError:
                pass

    def receive(self):
        try:
            if self._anc:
                data, anc, _, addr = self.sock.recvmsg(65536, self._anc)
                for level, kind, val in anc:
                    if level == socket.SOL_SOCKET and kind == SO_RXQ_OVFL and len(val) >= 4:
                        self.dropped = int.from_bytes(val[:4], sys.byteorder)
            else:
                data, addr = self.sock.recvfrom(65536)
        except TimeoutError:
            return None, time.perf_counter()
        self.last_address = f"{addr[0]}:{addr[1]}"
        return data.decode("utf-8", errors="replace"), time.perf_counter()

    def kernel_drops(self) -> int | None:
        """The kernel's drop count of this socket now (Linux ``/proc/net/udp``: it also
        counts drops after the last datagram received, which ``SO_RXQ_OVFL`` cannot
        report); ``None`` where not available."""
        try:
            ino = str(os.fstat(self.sock.fileno()).st_ino)
            for table in ("/proc/net/udp", "/proc/net/udp6"):
                with open(table) as fh:
                    for line in fh:
                        f = line.split()
                        if len(f) > 12 and f[9] == ino:
                            return int(f[12])
        except (OSError, ValueError):
            return None
        return None

    def close(self):
        d = self.kernel_drops()
        if d is not None:
            self.dropped = max(self.dropped or 0, d)
        self.sock.close()


class ZmqSource(Source):
    """A SUB socket connected to a publisher. A message over :data:`ZMQ_MAX_MESSAGE_BYTES`
    makes ZeroMQ drop the connection for good (a protocol error: unlike a lost connection,
    no automatic reconnect); the socket's monitor sees the disconnection, and when no new
    connection came within :data:`ZMQ_REDIAL_S` and every queued message has been read, the
    source dials again (counted in ``reconnects``). The oversized message itself is never
    read into memory."""

    def __init__(self, addr: Address):
        zmq = _zmq()
        self.zmq = zmq
        self.ctx = zmq.Context.instance()
        self.url = f"tcp://{addr.host}:{addr.port}"
        self.sock = self.ctx.socket(zmq.SUB)
        self.sock.setsockopt(zmq.RCVHWM, ZMQ_HWM)
        self.sock.setsockopt(zmq.MAXMSGSIZE, ZMQ_MAX_MESSAGE_BYTES)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.setsockopt_string(zmq.SUBSCRIBE, "")
        self.monitor = self.sock.get_monitor_socket(zmq.EVENT_DISCONNECTED | zmq.EVENT_CONNECTED)
        self.sock.connect(self.url)
        self.reconnects = 0
        self._lost_at = None
        self.poller = zmq.Poller()
        self.poller.register(self.sock, zmq.POLLIN)
        self.poller.register(self.monitor, zmq.POLLIN)

    def _events(self):
        from zmq.utils.monitor import parse_monitor_message

        while self.monitor.poll(0):
            ev = parse_monitor_message(self.monitor.recv_multipart())["event"]
            if ev == self.zmq.EVENT_DISCONNECTED:
                self._lost_at = time.perf_counter()
            elif ev == self.zmq.EVENT_CONNECTED:
                self._lost_at = None

    def receive(self):
        ready = dict(self.poller.poll(int(POLL_INTERVAL * 1000)))
        if self.monitor in ready:
            self._events()
        if self.sock not in ready:
            if self._lost_at is not None and time.perf_counter() - self._lost_at > ZMQ_REDIAL_S:
                self._lost_at = None   # queue drained, nobody reconnected: dial again
                self.reconnects += 1
                try:
                    self.sock.disconnect(self.url)
                except self.zmq.ZMQError:
                    pass
                self.sock.connect(self.url)
            return None, time.perf_counter()
        data = self.sock.recv()
        return data.decode("utf-8", errors="replace"), time.perf_counter()

    def close(self):
        try:
            self.sock.disable_monitor()
        except self.zmq.ZMQError:
            pass
        self.monitor.close(0)
        self.sock.close()


def open_source(addr: Address, stdin=None) -> Source:
    if addr.kind == "stdio":
        return LineSource(stdin)
    if addr.kind == "udp":
        return UdpSource(addr)
    if addr.kind == "zmq":
        return ZmqSource(addr)
    raise InputError("input", addr.text, "'-', udp://HOST:PORT or zmq+tcp://HOST:PORT")


# --------------------------------------------------------------------------- sinks


class Sink(_Endpoint):
    """Messages out, one text message per :meth:`send`."""

    def send(self, text: str) -> None:
        raise NotImplementedError


class LineSink(Sink):
    """Lines on a text stream (stdout), flushed after each."""

    def __init__(self, stream=None):
        self.stream = sys.stdout if stream is None else stream

    def send(self, text):
        self.stream.write(text + "\n")
        self.stream.flush()


class UdpSink(Sink):
    def __init__(self, addr: Address):
        self.sock = _udp_socket(addr.host)
        self.target = (addr.host, addr.port)

    def send(self, text):
        self.sock.sendto(text.encode("utf-8"), self.target)

    def close(self):
        self.sock.close()


class ZmqSink(Sink):
    """A bound PUB socket (``xpub=True``: XPUB, which can wait for a subscriber)."""

    def __init__(self, addr: Address, xpub: bool = False, linger_s: float = 2.0):
        zmq = _zmq()
        self.zmq = zmq
        self.ctx = zmq.Context.instance()
        self.sock = self.ctx.socket(zmq.XPUB if xpub else zmq.PUB)
        self.sock.setsockopt(zmq.SNDHWM, ZMQ_HWM)
        if xpub:   # at the high-water mark, send() says so (Again) and the drop is counted
            self.sock.setsockopt(zmq.XPUB_NODROP, 1)
        self.sock.setsockopt(zmq.LINGER, int(linger_s * 1000))
        self.dropped = 0
        try:
            self.sock.bind(f"tcp://{addr.host}:{addr.port}")
        except zmq.ZMQError as e:
            self.sock.close(0)
            raise InputError("zmq+tcp", addr.text, f"an address this machine can bind ({e})") from None

    def wait_subscriber(self, timeout_s: float) -> bool:
        """XPUB: wait up to ``timeout_s`` for a subscription; ``True`` if one came."""
        if self.sock.poll(int(timeout_s * 1000), self.zmq.POLLIN):
            self.sock.recv()
            return True
        return False

    def send(self, text, wait_s: float = 0.0):
        """Send without blocking: at the high-water mark the message is dropped (PUB: per
        subscriber, silently; XPUB: counted in ``dropped``). ``wait_s`` > 0 (XPUB): wait
        up to that long for room instead (the end message)."""
        zmq = self.zmq
        try:
            if wait_s > 0:
                self.sock.setsockopt(zmq.SNDTIMEO, int(wait_s * 1000))
                self.sock.send_string(text)
            else:
                self.sock.send_string(text, zmq.NOBLOCK)
        except zmq.Again:
            self.dropped += 1

    def close(self):
        self.sock.close()


class CsvSink(Sink):
    """A CSV file written as it goes: each line is written and flushed at once (readable
    with ``tail -f`` while the run lasts), so the file is *not* atomic: after a crash it
    holds every estimate up to the crash. An existing file is refused unless
    ``overwrite``; the directory must exist."""

    def __init__(self, path: str, overwrite: bool = False):
        from tendoscope.fileio import check_output_file

        if os.path.exists(path) and not overwrite:
            raise InputError("output", path, "a new file (it exists; --overwrite to replace it)")
        check_output_file(path, "output")
        try:
            self.fh = open(path, "w" if overwrite else "x", encoding="utf-8", newline="\n")
        except OSError as e:
            raise InputError("output", path, f"a writable file path ({e.strerror or e})") from None

    def send(self, text):
        self.fh.write(text + "\n")
        self.fh.flush()

    def close(self):
        self.fh.close()


def open_sink(addr: Address, overwrite: bool = False, stdout=None) -> Sink:
    if addr.kind == "stdio":
        return LineSink(stdout)
    if addr.kind == "udp":
        return UdpSink(addr)
    if addr.kind == "zmq":
        return ZmqSink(addr)
    return CsvSink(addr.path, overwrite)
