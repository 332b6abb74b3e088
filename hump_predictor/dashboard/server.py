"""The dashboard's web server: the page, its static files, and a WebSocket that pushes updates.

Starlette (the ASGI framework) serves ``/`` (the page), ``/static/`` (its JavaScript, CSS and
the vendored uPlot chart library, shipped in the package: the yard network has no internet),
``/api/snapshot`` (the state as JSON) and ``/ws``: each browser gets the whole state when it
connects, then every patch as it happens, so an update reaches the page as soon as the
message that caused it is handled.  uvicorn runs it.

It is a display: nothing a browser sends changes the node.  The one input it takes is the
bag player's controls (play, pause, rate, seek) in bag mode, which move the playback only.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import threading
from collections.abc import AsyncIterator, Callable
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from hump_predictor.checks import InputError
from hump_predictor.dashboard.player import BagPlayer
from hump_predictor.dashboard.state import YardState

STATIC_DIR = Path(__file__).resolve().parent / "static"
"""The page, its script and style, and the vendored uPlot (package data)."""
QUEUE_LIMIT = 5000
"""Patches waiting for one browser [-]; a browser that falls further behind is sent the
whole state again instead."""
PLAYER_TICK_S = 0.05
"""Period of the bag player's clock [s]."""
LOOPBACK = ("127.0.0.1", "::1", "localhost")
"""Bind addresses that keep the dashboard on this machine."""

Apply = Callable[[YardState], list[dict[str, Any]]]


def dumps(patch: dict[str, Any]) -> str:
    """A patch as JSON text; a NaN or infinity left in it is a bug, so it raises."""
    return json.dumps(patch, allow_nan=False, separators=(",", ":"))


def check_bind(host: str, port: int) -> None:
    """Refuse a port outside 1..65535 and an empty bind address (InputError)."""
    if not host:
        raise InputError("--bind", host, "-", "an IP address or host name (127.0.0.1 = loopback)")
    if not 1 <= port <= 65535:
        raise InputError("--port", port, "-", "a TCP port in 1..65535")


class Hub:
    """Holds the :class:`YardState` and pushes its patches to every connected browser.

    Changes come from other threads (the rclpy executor) through :meth:`submit`; they are
    applied on the server's event loop, one at a time, in arrival order.
    """

    def __init__(self, state: YardState, player: BagPlayer | None = None) -> None:
        self.state = state
        self.player = player
        self.clients: set[asyncio.Queue[str | None]] = set()
        self.applied = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._early: list[Apply] = []  # submitted before the loop ran
        self._lock = threading.Lock()

    def attach(self, loop: asyncio.AbstractEventLoop) -> None:
        """Start applying changes on ``loop`` (the server's), the early ones first."""
        with self._lock:
            self._loop = loop
            early, self._early = self._early, []
        for apply in early:
            self._apply(apply)

    def submit(self, apply: Apply) -> None:
        """Apply ``apply(state)`` on the server's loop and push the patches it returns.

        Thread-safe; the call returns at once.
        """
        with self._lock:
            loop = self._loop
            if loop is None:
                self._early.append(apply)
                return
        with contextlib.suppress(RuntimeError):  # the loop closed: the server is stopping
            loop.call_soon_threadsafe(self._apply, apply)

    def _apply(self, apply: Apply) -> None:
        self.broadcast(apply(self.state))
        self.applied += 1

    def broadcast(self, patches: list[dict[str, Any]]) -> None:
        """Queue ``patches`` for every browser (call on the loop)."""
        texts = [dumps(p) for p in patches]
        for queue in list(self.clients):
            if queue.qsize() + len(texts) > QUEUE_LIMIT:
                while not queue.empty():
                    queue.get_nowait()
                queue.put_nowait(None)  # None: send the whole state again
                continue
            for text in texts:
                queue.put_nowait(text)

    def snapshot(self) -> dict[str, Any]:
        """The state for a new browser, with the player's position in bag mode."""
        snap = self.state.snapshot()
        snap["player"] = None if self.player is None else self.player.view()
        return snap

    # -- the bag player (bag mode only) ------------------------------------------------------
    def control(self, command: dict[str, Any]) -> None:
        """A player command from a browser: ``{"control": "play"|"pause"|"rate"|"seek",
        "value": ...}`` (rate [-], seek [s from the bag's start]); ignored in live mode."""
        player = self.player
        if player is None:
            return  # live: read-only
        action = command.get("control")
        value = command.get("value")
        if action == "play":
            player.play()
        elif action == "pause":
            player.pause()
        elif action == "rate" and isinstance(value, int | float):
            player.set_rate(float(value))
        elif action == "seek" and isinstance(value, int | float) and math.isfinite(value):
            self.state = player.seek(float(value))
            snap = self.snapshot()
            self.broadcast([snap])
            return
        else:
            return
        self.broadcast([{"type": "player", "player": player.view()}])

    async def run_player(self) -> None:
        """Advance the bag player in real time while it plays (a task on the loop)."""
        player = self.player
        if player is None:
            return
        loop = asyncio.get_running_loop()
        last = loop.time()
        while True:
            await asyncio.sleep(PLAYER_TICK_S)
            now = loop.time()
            patches = player.advance(self.state, now - last)
            last = now
            if patches:
                self.broadcast([*patches, {"type": "player", "player": player.view()}])


async def _send_all(websocket: WebSocket, hub: Hub, queue: asyncio.Queue[str | None]) -> None:
    await websocket.send_text(dumps(hub.snapshot()))
    while True:
        text = await queue.get()
        await websocket.send_text(dumps(hub.snapshot()) if text is None else text)


async def _receive_all(websocket: WebSocket, hub: Hub) -> None:
    while True:
        text = await websocket.receive_text()
        try:
            command = json.loads(text)
        except ValueError:
            continue
        if isinstance(command, dict):
            hub.control(command)


def create_app(hub: Hub) -> Starlette:
    """The ASGI app of the dashboard around ``hub``."""

    async def index(request: Request) -> Response:
        return FileResponse(STATIC_DIR / "index.html", headers={"Cache-Control": "no-cache"})

    async def snapshot(request: Request) -> Response:
        return JSONResponse(json.loads(dumps(hub.snapshot())))

    async def stream(websocket: WebSocket) -> None:
        await websocket.accept()
        queue: asyncio.Queue[str | None] = asyncio.Queue()
        hub.clients.add(queue)
        tasks = [
            asyncio.create_task(_send_all(websocket, hub, queue)),
            asyncio.create_task(_receive_all(websocket, hub)),
        ]
        try:
            done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            for task in done:
                exc = task.exception()
                if exc is not None and not isinstance(exc, WebSocketDisconnect | RuntimeError):
                    raise exc
        finally:
            hub.clients.discard(queue)
            for task in tasks:
                task.cancel()

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        hub.attach(asyncio.get_running_loop())
        player = asyncio.create_task(hub.run_player())
        try:
            yield
        finally:
            player.cancel()

    return Starlette(
        routes=[
            Route("/", index),
            Route("/api/snapshot", snapshot),
            WebSocketRoute("/ws", stream),
            Mount("/static", StaticFiles(directory=STATIC_DIR), name="static"),
        ],
        lifespan=lifespan,
    )


def serve(hub: Hub, host: str, port: int, on_ready: Callable[[str], None] | None = None) -> None:
    """Run the dashboard with uvicorn until SIGINT/SIGTERM.

    Parameters
    ----------
    hub : Hub
    host : str
        Bind address; loopback unless another is named explicitly.
    port : int
        TCP port.
    on_ready : callable, optional
        Called with the page's URL once the server listens.
    """
    import uvicorn

    check_bind(host, port)
    config = uvicorn.Config(
        create_app(hub), host=host, port=port, log_level="warning", ws="websockets-sansio"
    )
    server = uvicorn.Server(config)

    async def main() -> None:
        task = asyncio.create_task(server.serve())
        while not server.started and not task.done():
            await asyncio.sleep(0.05)
        if server.started and on_ready is not None:
            shown = f"[{host}]" if ":" in host else host
            on_ready(f"http://{shown}:{port}/")
        await task

    asyncio.run(main())
