"""The coach's web page: an aiohttp server, the page, and its websocket.

A port of the coordinator actor (opened by the runner, like a camera): it serves the page
(``kerberos/coach_page/index.html``) and a websocket on ``/ws``. The actor ``push``es the
coordinator's snapshot, which goes to every page; what a page sends (a button: start,
stop, kick-off positions, a score) comes out of ``events()``. While at least one page shows
the camera pictures, the port subscribes to the robots' thumbnails (the robots send them
only while someone is subscribed) and forwards each to those pages.

Error handling: a port already in use is the user's error (``UserError`` naming it). A
page that sends something malformed is counted and ignored; a page that goes away is
forgotten.
"""

from __future__ import annotations

import asyncio
import base64
import json
import logging
from importlib import resources

from aiohttp import WSMsgType, web

from kerberos.errors import UserError
from kerberos.io import keys
from kerberos.io.bus import Bus, Inbox
from kerberos.io.ratelog import RateLimitedLog

log = logging.getLogger(__name__)
_rlog = RateLimitedLog(log)

EVENTS_KEPT = 64  # page events waiting for the actor; more are dropped (a page hammering buttons)
COMMANDS = ("start", "stop", "kickoff")


class WebUI:
    def __init__(self, host: str, port: int, bus: Bus) -> None:
        self.host, self.port, self.bus = host, port, bus
        self.name = f"http://{host}:{port}"
        self._pages: dict[web.WebSocketResponse, bool] = {}  # page -> shows thumbnails
        self._events: asyncio.Queue = asyncio.Queue(EVENTS_KEPT)
        self._runner: web.AppRunner | None = None
        self._thumbs = Inbox()
        self._thumb_sub = None
        self._thumb_task: asyncio.Task | None = None
        self.bad_messages = 0

    async def open(self) -> None:
        app = web.Application()
        app.router.add_get("/", self._page)
        app.router.add_get("/ws", self._socket)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        try:
            await web.TCPSite(self._runner, self.host, self.port).start()
        except OSError as exc:
            await self._runner.cleanup()
            raise UserError(f"coach page: cannot listen on {self.name}: {exc.strerror or exc}") from None
        self._thumb_task = asyncio.create_task(self._forward_thumbnails(), name="web-thumbnails")

    async def close(self) -> None:
        if self._thumb_task is not None:
            self._thumb_task.cancel()
            await asyncio.gather(self._thumb_task, return_exceptions=True)
        self._unsubscribe_thumbnails()
        for ws in list(self._pages):
            await ws.close()
        if self._runner is not None:
            await self._runner.cleanup()

    # --- for the actor --------------------------------------------------------------------

    async def events(self) -> dict:
        """The next thing a page asked for: {"command": ..., "robot": name or None} or a score."""
        return await self._events.get()

    async def push(self, snapshot: dict) -> None:
        """Send the coordinator's snapshot to every page."""
        await self._send_all(json.dumps({"type": "state", **snapshot}), lambda shows: True)

    # --- pages ----------------------------------------------------------------------------

    async def _page(self, request: web.Request) -> web.Response:
        html = resources.files("kerberos").joinpath("coach_page/index.html").read_text()
        return web.Response(text=html, content_type="text/html")

    async def _socket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=5.0)
        await ws.prepare(request)
        self._pages[ws] = False
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    self._on_page_message(ws, msg.data)
        finally:
            self._pages.pop(ws, None)
            self._update_thumbnail_interest()
        return ws

    def _on_page_message(self, ws, text: str) -> None:
        try:
            data = json.loads(text)
            kind = data["type"]
            if kind == "thumbnails":
                self._pages[ws] = bool(data["on"])
                self._update_thumbnail_interest()
            elif kind == "command" and data["command"] in COMMANDS:
                self._event({"command": data["command"], "robot": data.get("robot") or None})
            elif kind == "score":
                self._event({"command": "score", "our": int(data["our"]), "their": int(data["their"])})
            else:
                raise ValueError(f"unknown message {kind!r}")
        except (ValueError, KeyError, TypeError) as exc:
            self.bad_messages += 1
            _rlog.warning("page", "coach page sent something unusable: %s", exc)

    def _event(self, event: dict) -> None:
        try:
            self._events.put_nowait(event)
        except asyncio.QueueFull:
            self.bad_messages += 1

    async def _send_all(self, text: str, wanted) -> None:
        for ws, shows in list(self._pages.items()):
            if wanted(shows) and not ws.closed:
                try:
                    await ws.send_str(text)
                except (ConnectionError, RuntimeError):
                    self._pages.pop(ws, None)

    # --- thumbnails, only while a page shows them -----------------------------------------

    def _update_thumbnail_interest(self) -> None:
        wanted = any(self._pages.values())
        if wanted and self._thumb_sub is None:
            self._thumb_sub = self.bus.subscribe("thumbnail", self._thumbs, robot=keys.ANY_ROBOT)
        elif not wanted:
            self._unsubscribe_thumbnails()

    def _unsubscribe_thumbnails(self) -> None:
        if self._thumb_sub is not None:
            self.bus.unsubscribe(self._thumb_sub)
            self._thumb_sub = None

    async def _forward_thumbnails(self) -> None:
        while True:
            _, key, thumb = await self._thumbs.get()
            text = json.dumps({"type": "thumbnail", "robot": keys.robot_of(key), "camera": thumb.camera,
                               "jpeg": base64.b64encode(thumb.jpeg).decode("ascii")})
            await self._send_all(text, lambda shows: shows)
