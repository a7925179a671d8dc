"""The live control socket: JSON lines over a Unix socket, owner-only, nothing on the network.

A client sends one JSON object per line (``{"cmd": "goto", "robot": 3, "x": 0, "y": 0}``) and gets
one JSON object back (``{"ok": true}`` or ``{"ok": false, "error": "..."}``). Accepted commands are
handed to the daemon, which applies them at the start of its next tick.

The socket lives in a directory private to the user (``$XDG_RUNTIME_DIR``, else
``/tmp/susano-ai-UID/``, created 0700); the server refuses a directory that is not, and the client
refuses to talk to a socket that is not its user's. The server is bounded against misbehaving
clients: it holds at most ``control.max_connections`` connections (at the limit a new one takes
the place of the one idle the longest), closes a connection that sends no complete request for
``control.idle_timeout_s``, refuses lines longer than ``control.max_line_bytes``, answers every
error and counts it by reason (:class:`ControlStats`, in ``status`` and in every tick record as
``control.*``). Each wake-up of the event loop does a bounded amount of work: a few dozen accepts,
a few requests per connection. When the process is out of file descriptors a reserve descriptor
lets it still accept (and serve) a waiting connection; the condition is counted and logged once.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import json
import math
import os
import socket
import stat
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import structlog

from ..settings import ControlSettings
from ..tick.goals import ControlCommand, ControlParseError, parse_control

log = structlog.get_logger("control")

ACCEPT_BATCH = 32  # connections accepted per wake-up of the listening socket
LINES_PER_PASS = 8  # requests handled per connection per pass of the event loop
LISTEN_BACKLOG = 128
RECV_BYTES = 65536
ACCEPT_RETRY_S = 0.25  # out of descriptors with no reserve left: accepting pauses this long
_OUT_OF_FDS = (errno.EMFILE, errno.ENFILE, errno.ENOBUFS, errno.ENOMEM)
_MAX_INT_DIGITS = 300  # a JSON integer longer than this cannot become a float


class UnsafeSocketPath(OSError):
    """The socket, or its directory, is not private to this user: refused."""


# ---------------------------------------------------------------------------------------------
# Where the socket lives


def private_dir(uid: int | None = None) -> Path:
    """The directory the default socket uses when ``$XDG_RUNTIME_DIR`` is not usable."""
    uid = os.getuid() if uid is None else uid
    return Path(tempfile.gettempdir()) / f"susano-ai-{uid}"


def default_socket_path(setting: str = "", *, uid: int | None = None) -> Path:
    """``control.socket`` if set; else in ``$XDG_RUNTIME_DIR`` when it is set, absolute, a real
    directory owned by the user and not writable by group or others; else in :func:`private_dir`.
    Nothing is created here (the server does that, :func:`prepare_socket_dir`)."""
    if setting:
        return Path(setting)
    uid = os.getuid() if uid is None else uid
    runtime = os.environ.get("XDG_RUNTIME_DIR", "")
    if runtime and Path(runtime).is_absolute() and dir_problem(Path(runtime), uid) is None:
        return Path(runtime) / f"susano-ai-{uid}.sock"
    return private_dir(uid) / "susano-ai.sock"


def dir_problem(directory: Path, uid: int | None = None) -> str | None:
    """Why ``directory`` may not hold the socket, or None when it may: it must be a real directory
    (not a symlink) owned by ``uid`` and not writable by group or others; the private directory
    (:func:`private_dir`) must have no group or other permission at all (mode 0700)."""
    uid = os.getuid() if uid is None else uid
    try:
        st = os.lstat(directory)
    except FileNotFoundError:
        return f"{directory} does not exist"
    except OSError as exc:
        return f"{directory}: {exc.strerror}"
    if stat.S_ISLNK(st.st_mode):
        return f"{directory} is a symlink"
    if not stat.S_ISDIR(st.st_mode):
        return f"{directory} is not a directory"
    if st.st_uid != uid:
        return f"{directory} is owned by uid {st.st_uid}, not by this user (uid {uid})"
    mode = stat.S_IMODE(st.st_mode)
    private = directory == private_dir(uid)
    if mode & (0o077 if private else 0o022):
        need = "mode 0700" if private else "not writable by group or others"
        return f"{directory} has mode {mode:04o} (it must be {need})"
    return None


def prepare_socket_dir(directory: Path, uid: int | None = None) -> None:
    """Create the socket's directory (mode 0700) if it is missing; raise
    :class:`UnsafeSocketPath` if it is not private to the user (see :func:`dir_problem`)."""
    try:
        directory.mkdir(mode=0o700, parents=True)
    except FileExistsError:
        pass
    else:
        os.chmod(directory, 0o700)  # the umask may have taken the owner's bits away
    problem = dir_problem(directory, uid)
    if problem is not None:
        raise UnsafeSocketPath(f"refusing the control socket's directory: {problem}")


def check_socket(path: Path, uid: int | None = None) -> None:
    """Before a client connects: the directory is private to the user and ``path`` is a socket the
    user owns. Raises ConnectionError when there is none, :class:`UnsafeSocketPath` otherwise."""
    uid = os.getuid() if uid is None else uid
    missing = ConnectionError(
        f"no susano-ai daemon is listening on {path} (is `susano-ai run` going?)"
    )
    if not os.path.lexists(path.parent):
        raise missing
    problem = dir_problem(path.parent, uid)
    if problem is not None:
        raise UnsafeSocketPath(f"refusing to talk to {path}: {problem}")
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        raise missing from None
    if not stat.S_ISSOCK(st.st_mode):
        raise UnsafeSocketPath(f"refusing to talk to {path}: it is not a socket")
    if st.st_uid != uid:
        raise UnsafeSocketPath(
            f"refusing to talk to {path}: it is owned by uid {st.st_uid}, not by this user"
        )


# ---------------------------------------------------------------------------------------------
# The server


@dataclass
class ControlStats:
    """The control socket's counters: each refusal and error counted where it happens."""

    accepted: int = 0  # connections accepted (including the refused and evicted ones)
    refused_over_limit: int = 0  # answered and closed at once: every held one was brand new
    evicted: int = 0  # held connections closed to make room for a new one (longest idle first)
    idle_closed: int = 0  # closed after control.idle_timeout_s without a complete request
    too_long: int = 0  # a request line over control.max_line_bytes (answered, then closed)
    bad_request: dict[str, int] = field(default_factory=dict)  # by reason, each answered
    accept_errors: int = 0  # accept() failing (out of file descriptors...)
    send_failed: int = 0  # a client that did not read its answers (closed)
    commands: int = 0  # valid requests handled (status included)
    open: int = 0  # connections held now

    @property
    def rejected(self) -> int:
        """Requests answered with an error: too long or bad, all reasons."""
        return self.too_long + sum(self.bad_request.values())

    def to_dict(self) -> dict[str, int]:
        out = {k: v for k, v in vars(self).items() if isinstance(v, int)}
        out["rejected"] = self.rejected
        out.update({f"bad_request.{k}": n for k, n in sorted(self.bad_request.items())})
        return out


class _BadNumber(Exception):
    pass


@dataclass(eq=False)
class _Conn:
    sock: socket.socket
    batch: int  # the accept batch it came in
    since: float  # loop time of its accept or of its last complete request
    buf: bytearray = field(default_factory=bytearray)
    timer: asyncio.TimerHandle | None = None
    reading: bool = False
    eof: bool = False
    closed: bool = False


class ControlServer:
    """Serves the control socket; ``on_command`` gets each valid command, ``status`` answers."""

    def __init__(
        self,
        path: Path,
        on_command: Callable[[ControlCommand], None],
        status: Callable[[], dict[str, Any]],
        settings: ControlSettings | None = None,
        *,
        uid: int | None = None,
    ) -> None:
        self.path = path
        self._on_command = on_command
        self._status = status
        self._settings = settings if settings is not None else ControlSettings()
        self._uid = os.getuid() if uid is None else uid
        self.stats = ControlStats()
        self._sock: socket.socket | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._conns: dict[int, _Conn] = {}
        self._batch = 0
        self._spare: int | None = None  # a reserve descriptor for when the process runs out
        self._accept_failing = False
        self._at_limit = False
        self._paused: asyncio.TimerHandle | None = None
        self._warned: set[str] = set()

    @property
    def rejected(self) -> int:
        return self.stats.rejected

    def counts(self) -> dict[str, int]:
        """The counters as tick-record counts (``control.*``)."""
        return {f"control.{k}": v for k, v in self.stats.to_dict().items()}

    async def start(self) -> None:
        self._sock = self._listen()
        self._loop = asyncio.get_running_loop()
        self._spare = _reserve_fd()
        self._loop.add_reader(self._sock.fileno(), self._on_accept)

    def _listen(self) -> socket.socket:
        """Check the directory, replace a stale socket, bind (mode 0600) and listen."""
        prepare_socket_dir(self.path.parent, self._uid)
        if os.path.lexists(self.path):
            if not stat.S_ISSOCK(self.path.lstat().st_mode):
                raise OSError(f"{self.path} exists and is not a socket: refusing to replace it")
            if _is_live(self.path):
                raise OSError(f"{self.path}: another susano-ai daemon is listening there")
            self.path.unlink()  # left by a daemon that was killed
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            old = os.umask(0o177)  # the socket is created 0600: owner only
            try:
                sock.bind(str(self.path))
            finally:
                os.umask(old)
            os.chmod(self.path, 0o600)
            sock.listen(LISTEN_BACKLOG)
            sock.setblocking(False)
        except BaseException:
            sock.close()
            raise
        return sock

    async def close(self) -> None:
        if self._paused is not None:
            self._paused.cancel()
            self._paused = None
        for conn in list(self._conns.values()):
            self._close(conn)
        if self._sock is not None:
            if self._loop is not None:
                self._loop.remove_reader(self._sock.fileno())
            self._sock.close()
            self._sock = None
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()
        if self._spare is not None:
            os.close(self._spare)
            self._spare = None

    # -- accepting ------------------------------------------------------------------------------

    def _on_accept(self) -> None:
        assert self._sock is not None
        self._batch += 1
        for _ in range(ACCEPT_BATCH):
            try:
                conn, _ = self._sock.accept()
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionAbortedError:
                continue
            except OSError as exc:
                self._accept_failed(exc)
                return
            if self._accept_failing:
                self._accept_failing = False
                log.info("control socket accepting again", accept_errors=self.stats.accept_errors)
            self._admit(conn)

    def _accept_failed(self, exc: OSError) -> None:
        """accept() failed. Out of descriptors, the reserve one is let go so that a waiting
        connection can be accepted and served like any other (a ``halt`` still gets through);
        with no reserve left, accepting pauses a while instead of spinning. A failure with a
        connection waiting is counted, and logged once until accepting works again."""
        assert self._sock is not None and self._loop is not None
        if exc.errno in _OUT_OF_FDS and self._spare is not None:
            os.close(self._spare)
            self._spare = None
            try:
                conn, _ = self._sock.accept()
            except (BlockingIOError, InterruptedError):
                pass  # Linux reports EMFILE before it looks at the queue: nobody was waiting
            except OSError as again:
                self._failure(again)
            else:
                self._failure(exc)
                self._admit(conn)
            if self._spare is None:
                self._spare = _reserve_fd()
            if self._spare is not None:
                return
        else:
            self._failure(exc)
        self._loop.remove_reader(self._sock.fileno())
        self._paused = self._loop.call_later(ACCEPT_RETRY_S, self._resume_accepting)

    def _failure(self, exc: OSError) -> None:
        self.stats.accept_errors += 1
        if not self._accept_failing:
            self._accept_failing = True
            log.warning("control socket cannot accept", error=str(exc), open=len(self._conns))

    def _resume_accepting(self) -> None:
        self._paused = None
        if self._sock is not None and self._loop is not None:
            if self._spare is None:
                self._spare = _reserve_fd()
            self._loop.add_reader(self._sock.fileno(), self._on_accept)

    def _admit(self, sock: socket.socket) -> None:
        assert self._loop is not None
        self.stats.accepted += 1
        sock.setblocking(False)
        if len(self._conns) >= self._settings.max_connections:
            if not self._at_limit:
                self._at_limit = True
                log.warning("control socket at its connection limit", limit=len(self._conns))
            victim = min(
                (c for c in self._conns.values() if c.batch < self._batch),
                key=lambda c: c.since,
                default=None,
            )
            if victim is None:
                self.stats.refused_over_limit += 1
                limit = self._settings.max_connections
                with sock, contextlib.suppress(OSError):
                    sock.send(_reply(_error(f"too many connections ({limit}): try again")))
                return
            self.stats.evicted += 1
            self._send(victim, _error("closed: too many connections, this one was idle longest"))
            self._close(victim)
        conn = _Conn(sock, self._batch, self._loop.time())
        self._conns[sock.fileno()] = conn
        self.stats.open = len(self._conns)
        self._arm(conn)
        self._read(conn)  # a client sends its request right after connecting: serve it now

    def _arm(self, conn: _Conn) -> None:
        assert self._loop is not None
        if conn.timer is not None:
            conn.timer.cancel()
        conn.since = self._loop.time()
        conn.timer = self._loop.call_later(self._settings.idle_timeout_s, self._idle, conn)

    def _idle(self, conn: _Conn) -> None:
        if conn.closed:
            return
        self.stats.idle_closed += 1
        self._send(conn, _error(f"closed: no request for {self._settings.idle_timeout_s:g} s"))
        self._close(conn)

    # -- one connection ---------------------------------------------------------------------------

    def _read(self, conn: _Conn) -> None:
        if conn.closed:
            return
        try:
            data = conn.sock.recv(RECV_BYTES)
        except (BlockingIOError, InterruptedError):
            data = None
        except OSError:
            self._close(conn)
            return
        if data == b"":
            conn.eof = True
        elif data:
            conn.buf += data
        self._pump(conn)

    def _pump(self, conn: _Conn) -> None:
        """Handle a few complete requests; more wait for the next pass of the loop (reading is
        paused meanwhile), so one connection cannot hold the loop."""
        assert self._loop is not None
        limit = self._settings.max_line_bytes
        for _ in range(LINES_PER_PASS):
            if conn.closed:
                return
            end = conn.buf.find(b"\n")
            if end < 0:
                break
            line = bytes(conn.buf[:end])
            del conn.buf[: end + 1]
            if len(line) > limit:
                self._too_long(conn)
                return
            if not self._send(conn, self.handle(line)):
                return
            self._arm(conn)
        else:
            if b"\n" in conn.buf:
                self._set_reading(conn, False)
                self._loop.call_soon(self._pump, conn)
                return
        if len(conn.buf) > limit:
            self._too_long(conn)
        elif conn.eof:
            if conn.buf.strip():
                self._send(conn, self.handle(bytes(conn.buf)))
            self._close(conn)
        else:
            self._set_reading(conn, True)

    def _too_long(self, conn: _Conn) -> None:
        self.stats.too_long += 1
        self._warn_once("too_long", f"a request over {self._settings.max_line_bytes} bytes")
        self._send(conn, _error(f"request longer than {self._settings.max_line_bytes} bytes"))
        self._close(conn)

    def _set_reading(self, conn: _Conn, on: bool) -> None:
        assert self._loop is not None
        if conn.closed or conn.reading == on:
            return
        conn.reading = on
        if on:
            self._loop.add_reader(conn.sock.fileno(), self._read, conn)
        else:
            self._loop.remove_reader(conn.sock.fileno())

    def _send(self, conn: _Conn, answer: dict[str, Any]) -> bool:
        """Send an answer whole, or close a client that does not read its answers."""
        if conn.closed:
            return False
        data = _reply(answer)
        try:
            sent = conn.sock.send(data)
        except (BlockingIOError, InterruptedError):
            sent = 0
        except OSError:
            self._close(conn)
            return False
        if sent < len(data):
            self.stats.send_failed += 1
            self._close(conn)
            return False
        return True

    def _close(self, conn: _Conn) -> None:
        if conn.closed:
            return
        self._set_reading(conn, False)
        conn.closed = True
        if conn.timer is not None:
            conn.timer.cancel()
        self._conns.pop(conn.sock.fileno(), None)
        conn.sock.close()
        self.stats.open = len(self._conns)
        if self._at_limit and len(self._conns) < self._settings.max_connections:
            self._at_limit = False
        if self._spare is None and self._sock is not None:
            self._spare = _reserve_fd()  # the descriptor just freed becomes the reserve again

    # -- one request ----------------------------------------------------------------------------

    def handle(self, line: bytes) -> dict[str, Any]:
        """The answer to one request line; every error answered and counted by reason."""
        try:
            obj = json.loads(
                line.decode("utf-8"),
                parse_float=_parse_float,
                parse_int=_parse_int,
                parse_constant=_parse_constant,
            )
        except _BadNumber as exc:
            return self._bad("bad_number", str(exc))
        except (ValueError, RecursionError) as exc:  # not UTF-8, not JSON, nested too deep
            return self._bad("not_json", f"not JSON: {str(exc)[:200]}")
        try:
            command = parse_control(obj)
        except ControlParseError as exc:
            return self._bad("invalid", str(exc))
        except Exception as exc:  # a value parse_control did not foresee: answered all the same
            return self._bad("error", f"{type(exc).__name__}: {str(exc)[:200]}")
        try:
            answer: dict[str, Any] = {"ok": True}
            if command.verb == "status":
                answer["status"] = self._status()
            else:
                self._on_command(command)
        except Exception as exc:  # nothing a client sends goes unanswered, not even a bug
            return self._bad("error", f"{type(exc).__name__}: {str(exc)[:200]}")
        self.stats.commands += 1
        if command.verb != "status":
            log.info("control command", **command.to_json())
        return answer

    def _bad(self, reason: str, error: str) -> dict[str, Any]:
        self.stats.bad_request[reason] = self.stats.bad_request.get(reason, 0) + 1
        self._warn_once(reason, error)
        return _error(error)

    def _warn_once(self, reason: str, error: str) -> None:
        if reason not in self._warned:
            self._warned.add(reason)
            log.warning(
                "control socket: bad request (counted, logged once)", reason=reason, error=error
            )


def _parse_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _BadNumber(f"number out of range: {text[:24]}")
    return value


def _parse_int(text: str) -> int:
    if len(text.lstrip("-")) > _MAX_INT_DIGITS:
        raise _BadNumber(f"integer of {len(text)} digits out of range")
    return int(text)


def _parse_constant(text: str) -> float:
    raise _BadNumber(f"{text} is not a number a request may hold")


def _error(message: str) -> dict[str, Any]:
    return {"ok": False, "error": message}


def _reply(obj: dict[str, Any]) -> bytes:
    return (json.dumps(obj) + "\n").encode()


def _reserve_fd() -> int | None:
    try:
        return os.open(os.devnull, os.O_RDONLY)
    except OSError:
        return None


def _is_live(path: Path) -> bool:
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(0.5)
        try:
            s.connect(str(path))
        except OSError:
            return False
        return True


# ---------------------------------------------------------------------------------------------
# The client


def send_control(
    path: Path, request: dict[str, Any], timeout: float = 2.0, *, uid: int | None = None
) -> dict[str, Any]:
    """Send one request to a running daemon and return its answer (used by goto, halt, ...).
    The socket must be the user's, in a directory private to the user (:func:`check_socket`)."""
    check_socket(path, uid)
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(timeout)
        try:
            s.connect(str(path))
        except (FileNotFoundError, ConnectionRefusedError):
            raise ConnectionError(
                f"no susano-ai daemon is listening on {path} (is `susano-ai run` going?)"
            ) from None
        s.sendall(_reply(request))
        data = b""
        while not data.endswith(b"\n"):
            chunk = s.recv(4096)
            if not chunk:
                break
            data += chunk
    try:
        answer = json.loads(data)
    except ValueError:
        raise ConnectionError(f"the daemon on {path} sent an unreadable answer") from None
    if not isinstance(answer, dict):
        raise ConnectionError(f"the daemon on {path} sent an unreadable answer")
    return answer
