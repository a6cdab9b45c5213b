"""Where MeshCat commands go: a server process on loopback, a link to it, or a recording.

A *window* (MeshCat's word) is anything with ``send(command)``; ``meshcat.Visualizer``
only ever calls that. :class:`Connection` sends over ZeroMQ to a running server with
timeouts, so a dead or missing server raises :class:`~stickslip.exceptions.ViewerError`
instead of hanging the simulation. :class:`Recording` keeps the commands in memory, for
a self-contained HTML file that needs no server. The server process itself:
:mod:`.server`.
"""

from __future__ import annotations

from typing import Any, NoReturn

from ..exceptions import OptionalDependencyError, ParameterError, ViewerError

DEFAULT_TIMEOUT = 10.0  # [s] for the server to start and for each reply


def require_meshcat(purpose: str = "the MeshCat viewer") -> Any:
    """Import and return the ``meshcat`` module, or raise with the install hint."""
    try:
        import meshcat
        import meshcat.animation  # noqa: F401
        import meshcat.geometry  # noqa: F401
        import pinocchio.visualize  # noqa: F401  (imports its MeshCat visualizer, if it can)
        import umsgpack  # noqa: F401
        import yourdfpy  # noqa: F401
    except ImportError:
        raise OptionalDependencyError("meshcat", "meshcat", purpose) from None
    return meshcat


def pack(command: Any) -> bytes:
    """A MeshCat command as the msgpack bytes its viewer decodes."""
    import umsgpack

    return umsgpack.packb(command.lower())


class Recording:
    """A window that keeps every command, in order, instead of sending it."""

    web_url = None

    def __init__(self) -> None:
        self.messages: list[bytes] = []
        self.scene: Any = None  # the RobotScene recorded, if any

    def send(self, command: Any) -> None:
        self.messages.append(pack(command))


#: the ZeroMQ transports a MeshCat server can be reached by
ZMQ_SCHEMES = ("tcp", "ipc")


def check_zmq_url(url: str) -> str:
    """``url`` if it is a ZeroMQ address (``tcp://HOST:PORT`` or ``ipc://PATH``).

    Raises:
        ParameterError: anything else (a web ``http://`` URL, a bare word), naming it.
    """
    scheme, sep, rest = str(url).partition("://")
    ok = sep and scheme in ZMQ_SCHEMES and rest
    if ok and scheme == "tcp":
        host, colon, port = rest.rpartition(":")
        ok = bool(colon and host and (port.isdigit() and 0 < int(port) < 65536 or port == "*"))
    if not ok:
        hint = (" (that is the page's web address; the server prints its ZeroMQ one, "
                "tcp://127.0.0.1:6000)" if scheme in ("http", "https") else "")
        raise ParameterError(f"--zmq-url {url!r} is not a ZeroMQ address tcp://HOST:PORT or "
                             f"ipc://PATH{hint}")
    return url


#: the longest :meth:`Connection.close` waits for the server to take what was sent [s]
CLOSE_WAIT = 5.0


class Connection:
    """A ZeroMQ link to a running MeshCat server: pipelined, with timeouts.

    MeshCat's server answers each command with ``ok``. Commands are sent without
    waiting for their answers (a DEALER socket in front of the server's REP socket);
    answers are collected as they come, and the sender waits only when more than
    ``window`` are outstanding, or on :meth:`flush`. So a frame costs what packing it
    costs, not a round trip per body.

    Args:
        zmq_url: the server's ZeroMQ address, e.g. ``"tcp://127.0.0.1:6000"``.
        timeout: how long to wait for any answer [s].
        window: how many answers may be outstanding.

    Raises:
        ViewerError: no server answered within ``timeout``, or it refused a command.
    """

    def __init__(self, zmq_url: str, timeout: float = DEFAULT_TIMEOUT,
                 window: int = 256) -> None:
        import zmq

        check_zmq_url(zmq_url)
        self.zmq_url = zmq_url
        self.timeout = float(timeout)
        self.window = int(window)
        self._zmq = zmq
        self._socket: Any = zmq.Context.instance().socket(zmq.DEALER)
        self._socket.setsockopt(zmq.SNDTIMEO, self._ms(self.timeout))
        self._socket.setsockopt(zmq.LINGER, 0)
        try:
            self._socket.connect(zmq_url)
        except zmq.ZMQError as exc:
            self.close(flush=False)
            raise ViewerError(f"cannot connect to the MeshCat server at {zmq_url!r}: "
                              f"{exc}") from None
        self._pending = 0
        self.web_url = self._request(b"url").decode("utf-8")

    @staticmethod
    def _ms(seconds: float) -> int:
        return -1 if seconds < 0 else max(1, int(seconds * 1000))

    def _post(self, *frames: bytes) -> None:
        if self._socket is None:
            raise ViewerError(f"MeshCat connection to {self.zmq_url} is closed")
        try:
            self._socket.send_multipart([b"", *frames])
        except self._zmq.ZMQError as exc:
            self._broken(f"could not send ({exc})")
        self._pending += 1

    def _answer(self, wait: float) -> bytes | None:
        """The next answer, waiting up to ``wait`` [s] (-1: forever); None if none came."""
        if self._socket.poll(self._ms(wait) if wait != 0 else 0) == 0:
            return None
        frames = self._socket.recv_multipart()
        self._pending -= 1
        return frames[-1]

    def _collect(self, keep: int, wait: float) -> None:
        """Take answers until at most ``keep`` are outstanding (``wait`` [s] for each)."""
        while self._pending > keep:
            reply = self._answer(wait)
            if reply is None:
                if wait == 0:
                    return
                self._broken(f"did not answer within {wait:g} s")
            if reply != b"ok":
                raise ViewerError(f"MeshCat server at {self.zmq_url} refused a command: "
                                  f"{reply!r}")

    def _broken(self, why: str) -> NoReturn:
        self.close(flush=False)
        raise ViewerError(f"MeshCat server at {self.zmq_url} {why}") from None

    def _request(self, *frames: bytes, wait: float | None = None) -> bytes:
        """Send ``frames`` after all pending commands; return the answer to them."""
        wait = self.timeout if wait is None else wait
        self.flush()
        self._post(*frames)
        reply = self._answer(wait)
        if reply is None:
            self._broken(f"did not answer within {wait:g} s" if wait >= 0 else "closed")
        return reply

    def send(self, command: Any) -> None:
        """Send one command (``SetObject``, ``SetTransform``, ...); do not wait for it."""
        import umsgpack

        data = command.lower()
        self._post(data["type"].encode("utf-8"), data["path"].encode("utf-8"),
                   umsgpack.packb(data))
        self._collect(self.window, self.timeout)  # block only if too many are outstanding
        self._collect(0, 0)  # take what has already come, without waiting

    def flush(self) -> None:
        """Wait until the server has taken every command sent so far."""
        if self._socket is None:
            raise ViewerError(f"MeshCat connection to {self.zmq_url} is closed")
        self._collect(0, self.timeout)

    def wait_for_browser(self) -> None:
        """Block until a browser has the page open (MeshCat's ``wait``; Ctrl-C ends it)."""
        self._request(b"wait", wait=-1)

    def scene_html(self) -> str:
        """The server's scene as MeshCat's own static HTML page."""
        return self._request(b"get_scene").decode("utf-8")

    def close(self, flush: bool = True) -> None:
        """Disconnect (idempotent).

        With ``flush``, first wait until the server has taken every command sent (up to
        ``timeout``, and never more than :data:`CLOSE_WAIT`): the socket drops what is
        still queued when it closes, so a command sent just before closing would
        otherwise be lost. Pass ``flush=False`` when the server is known to be gone.
        """
        if self._socket is None:
            return
        if flush and self._pending:
            wait = CLOSE_WAIT if self.timeout < 0 else min(self.timeout, CLOSE_WAIT)
            try:
                self._collect(0, wait)
            except ViewerError:
                pass  # the server is gone or refused; closing is all that is left to do
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None

    @property
    def closed(self) -> bool:
        return self._socket is None
