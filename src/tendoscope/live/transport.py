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
    effect. No high-water mark: a slow subscriber queues messages rather than dropping them.
anything else (``live --output`` only)
    a CSV file path (see :class:`CsvSink`).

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

POLL_INTERVAL = 0.05
"""[s] longest a receive call blocks before the loop checks its time limits."""

UDP_RECEIVE_BUFFER = 4 * 1024 * 1024
"""[bytes] UDP receive buffer asked of the OS, so that bursts (a replay at full speed) are
queued rather than dropped while an estimate is computed."""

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
    """Text lines from a stream (stdin): blocks until a line or EOF."""

    def __init__(self, stream=None):
        self.stream = sys.stdin if stream is None else stream

    def receive(self):
        line = self.stream.readline()
        t = time.perf_counter()
        if line == "":
            raise EOFError
        return line, t


class UdpSource(Source):
    def __init__(self, addr: Address):
        self.sock = _udp_socket(addr.host)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECEIVE_BUFFER)
            self.sock.bind((addr.host, addr.port))
        except OSError as e:
            self.sock.close()
            raise InputError("input", addr.text, f"an address this machine can bind ({e.strerror or e})") from None
        self.sock.settimeout(POLL_INTERVAL)

    def receive(self):
        try:
            data = self.sock.recv(65536)
        except TimeoutError:
            return None, time.perf_counter()
        return data.decode("utf-8", errors="replace"), time.perf_counter()

    def close(self):
        self.sock.close()


class ZmqSource(Source):
    def __init__(self, addr: Address):
        zmq = _zmq()
        self.ctx = zmq.Context.instance()
        self.sock = self.ctx.socket(zmq.SUB)
        self.sock.setsockopt(zmq.RCVHWM, 0)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.setsockopt_string(zmq.SUBSCRIBE, "")
        self.sock.connect(f"tcp://{addr.host}:{addr.port}")
        self.poller = zmq.Poller()
        self.poller.register(self.sock, zmq.POLLIN)

    def receive(self):
        if not self.poller.poll(int(POLL_INTERVAL * 1000)):
            return None, time.perf_counter()
        data = self.sock.recv()
        return data.decode("utf-8", errors="replace"), time.perf_counter()

    def close(self):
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
        self.sock.setsockopt(zmq.SNDHWM, 0)
        self.sock.setsockopt(zmq.LINGER, int(linger_s * 1000))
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

    def send(self, text):
        self.sock.send_string(text)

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
