"""A local stand-in for Anthropic's Messages API, for tests: nothing leaves 127.0.0.1.

    with StubAnthropic([text("```meo\\n...\\n```"), status(529)]) as stub:
        translator = AnthropicTranslator(api_key="k", base_url=stub.base_url)
        ...
        stub.requests  # every request received: path, headers, JSON body

Each POST /v1/messages takes the next scripted reply, in order. A request beyond the script gets
HTTP 400 with `x-should-retry: false` (and is recorded), so a test that asks too often fails
instead of hanging. The server runs in a daemon thread, answers on an ephemeral port, stops when
the `with` block ends, and stops by itself after `lifetime` seconds in any case.
"""

from __future__ import annotations

import dataclasses
import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


@dataclasses.dataclass(frozen=True)
class Reply:
    """One scripted answer."""

    status: int = 200
    body: dict[str, Any] | None = None
    headers: tuple[tuple[str, str], ...] = ()
    delay: float = 0.0
    """Seconds to wait before answering (cut short when the stub stops)."""


def text(reply_text: str, *, model: str = "stub-model", delay: float = 0.0) -> Reply:
    """A successful Messages API reply whose content is one text block."""
    return Reply(200, {
        "id": "msg_stub",
        "type": "message",
        "role": "assistant",
        "model": model,
        "content": [{"type": "text", "text": reply_text}],
        "stop_reason": "end_turn",
        "stop_sequence": None,
        "usage": {"input_tokens": 10, "output_tokens": 10, "cache_creation_input_tokens": 0,
                  "cache_read_input_tokens": 0},
    }, delay=delay)


_ERROR_TYPES = {400: "invalid_request_error", 401: "authentication_error", 404: "not_found_error",
                429: "rate_limit_error", 500: "api_error", 529: "overloaded_error"}


def status(code: int, message: str | None = None, *, retry_after_ms: int = 1) -> Reply:
    """An API error reply in the Messages API's error shape. `retry-after-ms` keeps the SDK's
    retries fast."""
    kind = _ERROR_TYPES.get(code, "api_error")
    return Reply(code, {"type": "error", "error": {"type": kind, "message": message or kind}},
                 headers=(("retry-after-ms", str(retry_after_ms)),))


def hang(seconds: float) -> Reply:
    """An answer that comes only after `seconds` (for timeouts)."""
    return dataclasses.replace(text("too late"), delay=seconds)


@dataclasses.dataclass
class Request:
    """What the stub received."""

    path: str
    headers: dict[str, str]
    body: dict[str, Any]


class StubAnthropic:
    """The stub server; use as a context manager."""

    def __init__(self, script: list[Reply], *, lifetime: float = 60.0):
        self.script = list(script)
        self.requests: list[Request] = []
        self.lifetime = lifetime
        self._lock = threading.Lock()
        self._stopped = threading.Event()
        self._stop_lock = threading.Lock()
        self._server: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None
        self._timer: threading.Timer | None = None

    @property
    def base_url(self) -> str:
        host, port = self._server.server_address[:2]
        return f"http://{host}:{port}"

    @property
    def unanswered(self) -> int:
        """Scripted replies not yet used."""
        return len(self.script)

    def __enter__(self) -> StubAnthropic:
        stub = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # quiet
                pass

            def do_POST(self):
                length = int(self.headers.get("content-length") or 0)
                raw = self.rfile.read(length) if length else b""
                try:
                    body = json.loads(raw or b"{}")
                except ValueError:
                    body = {"_raw": raw.decode("utf-8", "replace")}
                with stub._lock:
                    stub.requests.append(Request(self.path, dict(self.headers.items()), body))
                    reply = stub.script.pop(0) if stub.script else None
                if reply is None:
                    reply = Reply(400, {"type": "error", "error": {
                        "type": "invalid_request_error", "message": "stub: no reply scripted"}},
                        headers=(("x-should-retry", "false"),))
                elif self.path.split("?")[0] != "/v1/messages":
                    reply = Reply(404, {"type": "error", "error": {
                        "type": "not_found_error", "message": f"stub: no route {self.path}"}})
                if reply.delay and stub._stopped.wait(reply.delay):
                    return  # stopping: drop the connection
                payload = json.dumps(reply.body or {}).encode()
                try:
                    self.send_response(reply.status)
                    self.send_header("content-type", "application/json")
                    self.send_header("content-length", str(len(payload)))
                    self.send_header("request-id", "req_stub")
                    for name, value in reply.headers:
                        self.send_header(name, value)
                    self.end_headers()
                    self.wfile.write(payload)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (a timeout): fine

        self._server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._server.daemon_threads = True
        self._thread = threading.Thread(target=self._server.serve_forever,
                                        kwargs={"poll_interval": 0.05}, daemon=True)
        self._thread.start()
        self._timer = threading.Timer(self.lifetime, self.stop)
        self._timer.daemon = True
        self._timer.start()
        return self

    def stop(self) -> None:
        """Stop serving (idempotent); wakes any delayed answer."""
        with self._stop_lock:
            if self._stopped.is_set():
                return
            self._stopped.set()
            if self._timer is not None:
                self._timer.cancel()
            if self._server is not None:
                self._server.shutdown()
                self._server.server_close()

    def __exit__(self, *exc) -> None:
        self.stop()
        if self._thread is not None:
            self._thread.join(timeout=5)


def free_port() -> int:
    """A port on 127.0.0.1 that nothing listens on (for connection-refused tests)."""
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]
