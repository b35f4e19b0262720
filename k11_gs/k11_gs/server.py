"""The ground station's web app (ROS-free): FastAPI over a :class:`GsState` and a control
backend, served by uvicorn on a socket the caller binds.

* ``GET /`` the page, ``/static/...`` its script and style (the package's share; no CDN);
* ``GET /api/state`` one snapshot, ``GET /api/catalogue`` the fault catalogue;
* ``POST /api/inject``, ``/api/clear``, ``/api/pause``: controls, each needing the session
  token (header ``X-K11-Token``); validated here (``controls``), then handed to the
  backend; the answer is ``{"ok": bool, "message": str}`` (HTTP 400 refused, 403 no
  token, 502 the graph refused or did not answer);
* ``WS /ws?token=...``: the state pushed at ``push_hz`` of wall time (the newest snapshot
  each time, never a queue), and manual drive: ``{"type": "hold", "v_m_s", "omega_rad_s"}``
  repeated while a key is held, ``{"type": "release"}``; without the token a hold is
  answered with an error and nothing moves. Closing the socket releases the drive.

The backend (the node) implements :class:`ControlBackend`; every request, taken or
refused, is logged through ``log(level, text)``.
"""
from __future__ import annotations

import asyncio
import json
import os
import socket
import threading
import time
from typing import Any, Callable, Dict, Optional, Protocol, Tuple

from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from .controls import (
    ControlError,
    DriveLimits,
    InjectRequest,
    catalogue,
    token_ok,
    validate_clear,
    validate_drive,
    validate_inject,
    validate_pause,
)
from .state import GsState

TOKEN_HEADER = 'X-K11-Token'


class ControlBackend(Protocol):
    """What the node does with a validated request; each returns (ok, message)."""

    def inject(self, request: InjectRequest) -> Tuple[bool, str]: ...

    def clear(self, fault_id: str) -> Tuple[bool, str]: ...

    def pause(self, paused: bool) -> Tuple[bool, str]: ...

    def drive_hold(self, v_m_s: float, omega_rad_s: float, client: str) -> None: ...

    def drive_release(self, client: str, why: str) -> None: ...


Log = Callable[[str, str], None]


def create_app(state: GsState, backend: ControlBackend, token: str, static_dir: str,
               limits: Optional[DriveLimits] = None, push_hz: float = 10.0,
               log: Optional[Log] = None, clock: Callable[[], float] = time.monotonic
               ) -> FastAPI:
    """The app. ``static_dir`` holds index.html and its assets."""
    if not 1.0 <= push_hz <= 60.0:
        raise ValueError(f'push_hz must be in [1, 60], got {push_hz}')
    say: Log = log or (lambda level, text: None)
    limits = limits if limits is not None else DriveLimits()
    app = FastAPI(title='K11 ground station', docs_url=None, redoc_url=None,
                  openapi_url=None)
    # follow_symlink: a --symlink-install share links each file to the build tree.
    app.mount('/static', StaticFiles(directory=static_dir, follow_symlink=True), name='static')
    index = os.path.join(static_dir, 'index.html')
    counter = {'n': 0}

    @app.get('/')
    def page() -> FileResponse:
        return FileResponse(index, headers={'Cache-Control': 'no-store'})

    @app.get('/api/state')
    def get_state() -> JSONResponse:
        return JSONResponse(state.snapshot(clock()))

    @app.get('/api/catalogue')
    def get_catalogue() -> JSONResponse:
        return JSONResponse({'modes': catalogue(),
                             'drive': {'max_speed_m_s': limits.max_speed_m_s,
                                       'max_turn_rad_s': limits.max_turn_rad_s}})

    def control(name: str, body: Any, given: Optional[str], client: str,
                act: Callable[[Any], Tuple[bool, str]],
                check: Callable[[Any], Any]) -> JSONResponse:
        if not token_ok(token, given):
            text = f'{name} refused: no valid session token (the page is read-only)'
            say('warning', f'{text} (from {client})')
            state.event(None, 'control', text)
            return JSONResponse({'ok': False, 'message': text}, status_code=403)
        try:
            request = check(body)
        except ControlError as exc:
            text = f'{name} refused: {exc}'
            say('warning', f'{text} (from {client})')
            state.event(None, 'control', text)
            return JSONResponse({'ok': False, 'message': text}, status_code=400)
        ok, message = act(request)
        text = f'{name}: {message}' if ok else f'{name} failed: {message}'
        say('info' if ok else 'warning', f'{text} (from {client})')
        state.event(None, 'control', text)
        return JSONResponse({'ok': ok, 'message': text}, status_code=200 if ok else 502)

    async def body_of(request: Request) -> Any:
        try:
            return await request.json()
        except (ValueError, UnicodeDecodeError):
            return None

    def who(request: Any) -> str:
        c = request.client
        return f'{c.host}:{c.port}' if c else '?'

    def control_route(path: str, action: str, apply: Any, validate: Any) -> None:
        async def endpoint(request: Request) -> JSONResponse:
            body = await body_of(request)
            return await asyncio.to_thread(control, action, body,
                                           request.headers.get(TOKEN_HEADER), who(request),
                                           apply, validate)
        app.add_api_route(path, endpoint, methods=['POST'], name=action)

    for path, action, apply, validate in (
            ('/api/inject', 'inject_fault', backend.inject, validate_inject),
            ('/api/clear', 'clear_faults', backend.clear, validate_clear),
            ('/api/pause', 'pause', backend.pause, validate_pause)):
        control_route(path, action, apply, validate)

    @app.websocket('/ws')
    async def ws(websocket: WebSocket) -> None:
        await websocket.accept()
        counter['n'] += 1
        client = f'ws{counter["n"]}@{who(websocket)}'
        allowed = token_ok(token, websocket.query_params.get('token'))
        period = 1.0 / push_hz
        heavy_every = max(1, int(round(push_hz)))
        await websocket.send_text(json.dumps({'type': 'hello', 'control': allowed,
                                              'client': client}))

        async def push() -> None:
            # The latest values at push_hz; the histories (the bulk) once a second.
            n = 0
            while True:
                snap = state.snapshot(clock(), heavy=n % heavy_every == 0)
                snap['type'] = 'state'
                await websocket.send_text(json.dumps(snap))
                n += 1
                await asyncio.sleep(period)

        async def receive() -> None:
            refused_logged = False
            while True:
                text = await websocket.receive_text()
                try:
                    msg = json.loads(text)
                except ValueError:
                    msg = None
                kind = msg.get('type') if isinstance(msg, dict) else None
                if kind == 'release':
                    if allowed:
                        backend.drive_release(client, 'released')
                    continue
                if kind != 'hold':
                    await websocket.send_text(json.dumps(
                        {'type': 'error', 'message': f'unknown message {text[:80]!r}'}))
                    continue
                if not allowed:
                    if not refused_logged:
                        refused_logged = True
                        say('warning', f'manual drive refused: no valid session token '
                                       f'(from {client})')
                    await websocket.send_text(json.dumps(
                        {'type': 'error', 'message': 'manual drive refused: no valid session '
                                                     'token (the page is read-only)'}))
                    continue
                try:
                    drive = validate_drive(msg, limits)
                    backend.drive_hold(drive.v_m_s, drive.omega_rad_s, client)
                except ControlError as exc:
                    backend.drive_release(client, 'bad hold')
                    say('warning', f'manual drive refused: {exc} (from {client})')
                    await websocket.send_text(json.dumps(
                        {'type': 'error', 'message': f'manual drive refused: {exc}'}))

        tasks = [asyncio.create_task(push()), asyncio.create_task(receive())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            for task in tasks:
                task.cancel()
            for task in tasks:
                if task.done() and not task.cancelled():
                    task.exception()   # retrieved: a closed socket is the normal end
            if allowed:
                backend.drive_release(client, 'connection closed')

    return app


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on (host, port); port 0 = any free one."""
    family = socket.AF_INET6 if ':' in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    sock.listen(64)
    sock.set_inheritable(True)
    return sock


class ServerThread:
    """uvicorn serving ``app`` on ``sock`` in a daemon thread; :meth:`stop` ends it."""

    def __init__(self, app: FastAPI, sock: socket.socket) -> None:
        import uvicorn
        self.sock = sock
        config = uvicorn.Config(app, log_level='warning', lifespan='off', ws='websockets-sansio',
                                ws_ping_interval=5.0, ws_ping_timeout=5.0)
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self._run, name='k11_gs_http', daemon=True)
        self.error: Optional[BaseException] = None

    def _run(self) -> None:
        try:
            self.server.run(sockets=[self.sock])
        except BaseException as exc:   # noqa: B036 (reported by the node, not lost)
            self.error = exc

    def start(self) -> 'ServerThread':
        self.thread.start()
        return self

    def stop(self, timeout_s: float = 5.0) -> None:
        self.server.should_exit = True
        self.thread.join(timeout_s)
        try:
            self.sock.close()
        except OSError:
            pass


def address_of(sock: socket.socket) -> Dict[str, Any]:
    host, port = sock.getsockname()[:2]
    return {'host': host, 'port': port}
